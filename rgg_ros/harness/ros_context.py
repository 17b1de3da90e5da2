"""An rclpy context on one domain with an executor spinning on a background thread.

The demo, the node benchmark and the tests talk to nodes in other processes from inside a
program that has other work to do; this keeps their in-process nodes spinning meanwhile and
always shuts the executor and the context down again.
"""
from __future__ import annotations

import os
import threading
from contextlib import contextmanager
from typing import Iterator

import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor

EXECUTOR_THREADS = 2


class SpinningContext:
    """``context`` for nodes; ``add(node)`` puts a node on the background executor."""

    def __init__(self, domain_id: int):
        # Discovery stays on this machine (as in the child processes, see launcher.ros_environment).
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(domain_id))
        self.executor = MultiThreadedExecutor(num_threads=EXECUTOR_THREADS, context=self.context)
        self._nodes = []
        self._thread = threading.Thread(target=self._spin, name="ros-executor", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # the context was shut down under the executor: nothing left to spin
            pass

    def add(self, node):
        self._nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self) -> None:
        self.executor.shutdown()
        for node in self._nodes:
            node.destroy_node()
        self._nodes = []
        rclpy.try_shutdown(context=self.context)
        self._thread.join()


@contextmanager
def spinning_context(domain_id: int) -> Iterator[SpinningContext]:
    ctx = SpinningContext(domain_id)
    try:
        yield ctx
    finally:
        ctx.close()
