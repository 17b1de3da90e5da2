"""A recorder node: subscribes to topics and writes them to a rosbag2 bag with ``rosbags``.

Messages are received raw (their CDR bytes, as rmw delivers them) and written unchanged, which
is exactly what ``ros2 bag record`` stores (with ``use_sim_time``, as ``rgg demo`` runs it, each
under the simulated time it arrived at, as ``ros2 bag record --use-sim-time``); rosbags' typestore supplies the message definitions
and type hashes. Odometry is decimated (every ODOM_RECORD_EVERY-th message), and each topic's
QoS goes into the bag's metadata so a replay latches the plan and the goal again.
"""
from __future__ import annotations

import importlib
import queue
import threading
from collections import Counter
from dataclasses import replace
from pathlib import Path

from rclpy.node import Node
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Writer
from rosbags.typesys import Stores, get_typestore

from rgg_ros.interface.topics import CLOCK, ODOM, ODOM_RECORD_EVERY, RECORDED_TOPICS, RECORDER_DEPTH, Topic
from rgg_ros.interface.qos import qos_profile

BAG_VERSION = 9                 # rosbag2's format in Jazzy
TYPESTORE = Stores.ROS2_JAZZY
_DEFAULT_DURATION = QosTime(0, 0)   # rmw's "unspecified": the default (infinite) deadline etc.


def message_class(msgtype: str):
    """nav_msgs/msg/Path -> nav_msgs.msg.Path."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def bag_qos(topic: Topic) -> Qos:
    q = topic.qos
    return Qos(QosHistory.KEEP_LAST, q.depth,
               QosReliability.RELIABLE if q.reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if q.transient_local else QosDurability.VOLATILE,
               _DEFAULT_DURATION, _DEFAULT_DURATION, QosLiveliness.AUTOMATIC, _DEFAULT_DURATION, False)


class BagRecorder(Node):
    """Records ``topics`` into a new bag at ``path`` until ``close``.

    SQLite (the bag's storage) may only be used from the thread that opened it, and executor
    callbacks run on any thread: callbacks queue the raw messages, one writer thread owns the bag.
    """

    def __init__(self, path: str | Path, topics: tuple[Topic, ...] = RECORDED_TOPICS,
                 decimate: dict[str, int] | None = None, name: str = "bag_recorder", **kwargs):
        super().__init__(name, **kwargs)
        self.path = Path(path)
        self.decimate = ({ODOM.name: ODOM_RECORD_EVERY, CLOCK.name: ODOM_RECORD_EVERY} if decimate is None
                         else dict(decimate))
        self.received: Counter = Counter()   # per topic, before decimation
        self.written: Counter = Counter()
        self._topics = tuple(topics)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._opened = threading.Event()
        self._open_error: Exception | None = None
        self._closed = False
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._write_loop, name="bag-writer", daemon=True)
        self._thread.start()
        self._opened.wait()
        if self._open_error is not None:
            raise self._open_error
        for topic in self._topics:
            self.create_subscription(message_class(topic.msgtype), topic.name,
                                     lambda raw, t=topic.name: self._on_message(t, raw),
                                     qos_profile(replace(topic.qos, depth=max(topic.qos.depth, RECORDER_DEPTH))),
                                     raw=True)

    def _on_message(self, topic: str, raw: bytes) -> None:
        with self._lock:
            if self._closed:
                return
            n = self.received[topic]
            self.received[topic] += 1
            if n % self.decimate.get(topic, 1):
                return
            self.written[topic] += 1
            self._queue.put((topic, self.get_clock().now().nanoseconds, raw))

    def _write_loop(self) -> None:
        try:
            writer = Writer(self.path, version=BAG_VERSION)
            writer.open()
            typestore = get_typestore(TYPESTORE)
            connections = {t.name: writer.add_connection(t.name, t.msgtype, typestore=typestore,
                                                         offered_qos_profiles=[bag_qos(t)]) for t in self._topics}
        except Exception as e:  # surfaced to the constructor
            self._open_error = e
            self._opened.set()
            return
        self._opened.set()
        try:
            while (item := self._queue.get()) is not _CLOSE:
                topic, stamp, raw = item
                writer.write(connections[topic], stamp, raw)
        finally:
            writer.close()

    def close(self) -> None:
        """Write what is queued, then close the bag (its metadata is written now)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
        self._queue.put(_CLOSE)
        self._thread.join()


_CLOSE = object()   # tells the writer thread to finish
