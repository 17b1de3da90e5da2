"""Read a recorded bag back into plans, attributions, odometry, goals, diagnostics and episodes.

Everything is tied together by stamps: an episode's goal and its plan carry the stamp of the
episode's first state, and odometry belongs to the episode whose start precedes it.
"""
from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from rgg_ros.interface import topics as itf

NS_PER_S = 1_000_000_000


def _stamp_ns(stamp) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


@dataclass
class RecordedStatus:
    bag_time_ns: int
    name: str
    level: str
    message: str
    values: dict


@dataclass
class RecordedPlan:
    bag_time_ns: int
    stamp_ns: int                       # the stamp of the state it was planned from
    xy: np.ndarray                      # (N, 2) one pose per simulator step
    attribution: np.ndarray | None = None   # (K - 1,) one value per knot transition
    attribution_label: str = ""

    @property
    def empty(self) -> bool:
        return len(self.xy) == 0

    @property
    def knots_xy(self) -> np.ndarray:
        """The planned knots: every stride-th pose, stride from the attribution's length."""
        if self.attribution is None or len(self.attribution) == 0 or self.empty:
            return self.xy
        stride = (len(self.xy) - 1) // len(self.attribution)
        return self.xy[::stride] if stride >= 1 else self.xy


@dataclass
class BagContents:
    counts: Counter = field(default_factory=Counter)    # messages per topic in the bag
    msgtypes: dict = field(default_factory=dict)
    plans: list[RecordedPlan] = field(default_factory=list)
    odom_stamps_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    odom_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    goals: list[tuple[int, np.ndarray]] = field(default_factory=list)   # (stamp_ns, xy)
    statuses: list[RecordedStatus] = field(default_factory=list)
    episodes: list[dict] = field(default_factory=list)

    @property
    def plan_statuses(self) -> list[RecordedStatus]:
        return [s for s in self.statuses if s.name == itf.PLAN_STATUS_NAME]

    def episode_plans(self, episode: dict) -> list[RecordedPlan]:
        return [p for p in self.plans if p.stamp_ns == episode["start_stamp_ns"] and not p.empty]

    def episode_odom(self, episode: dict) -> np.ndarray:
        """Recorded (decimated) positions from the episode's start to the next episode's start."""
        starts = sorted(e["start_stamp_ns"] for e in self.episodes)
        begin = episode["start_stamp_ns"]
        later = [s for s in starts if s > begin]
        end = later[0] if later else np.iinfo(np.int64).max
        keep = (self.odom_stamps_ns >= begin) & (self.odom_stamps_ns < end)
        return self.odom_xy[keep]


def bag_messages(path: str | Path, counts: Counter, msgtypes: dict):
    """Every message of the bag at ``path`` in bag order, deserialized, as (topic, bag time in ns,
    message); ``counts`` (messages per topic) and ``msgtypes`` (type per topic) are filled in."""
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for c in reader.connections:
            msgtypes[c.topic] = c.msgtype
        for connection, bag_time, raw in reader.messages():
            counts[connection.topic] += 1
            yield connection.topic, bag_time, reader.deserialize(raw, connection.msgtype)


def read_bag(path: str | Path) -> BagContents:
    out = BagContents()
    attributions = []
    odom_t, odom_xy = [], []
    for topic, bag_time, msg in bag_messages(path, out.counts, out.msgtypes):
        if topic == itf.PLAN.name:
            xy = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]).reshape(-1, 2)
            out.plans.append(RecordedPlan(bag_time, _stamp_ns(msg.header.stamp), xy))
        elif topic == itf.PLAN_ATTRIBUTION.name:
            label = msg.layout.dim[0].label if msg.layout.dim else ""
            attributions.append((np.asarray(msg.data, dtype=np.float64), label))
        elif topic == itf.ODOM.name:
            odom_t.append(_stamp_ns(msg.header.stamp))
            odom_xy.append([msg.pose.pose.position.x, msg.pose.pose.position.y])
        elif topic == itf.GOAL_POSE.name:
            out.goals.append((_stamp_ns(msg.header.stamp), np.array([msg.pose.position.x, msg.pose.position.y])))
        elif topic == itf.DIAGNOSTICS.name:
            for s in msg.status:
                out.statuses.append(RecordedStatus(bag_time, s.name, itf.level_name(s.level), s.message,
                                                   {kv.key: kv.value for kv in s.values}))
        elif topic == itf.EPISODE.name:
            out.episodes.append(json.loads(msg.data))
    # The planner publishes a plan and then its attribution: pair them in order.
    for plan, (values, label) in zip(out.plans, attributions):
        plan.attribution, plan.attribution_label = values, label
    out.odom_stamps_ns = np.asarray(odom_t, dtype=np.int64)
    out.odom_xy = np.asarray(odom_xy, dtype=np.float64).reshape(-1, 2)
    out.episodes.sort(key=lambda e: e["episode"])
    return out
