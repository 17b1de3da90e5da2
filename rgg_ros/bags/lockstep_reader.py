"""What reading a lockstep bag back (locomotion, block stacking) shares: the message counts, the
planner's statuses, the episodes and each plan's attribution. The planner publishes a plan's
trajectory (and path) and then its attribution, so the attributions pair with the non-empty
trajectories in order; which topics carry the states and the plans is each reader's own.
"""
from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from rgg_ros.bags.reader import RecordedStatus, bag_messages
from rgg_ros.interface import topics as itf


@dataclass
class LockstepBag:
    counts: Counter = field(default_factory=Counter)    # messages per topic in the bag
    msgtypes: dict = field(default_factory=dict)
    state_stamps_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    plans: list = field(default_factory=list)            # non-empty plans in bag order
    statuses: list[RecordedStatus] = field(default_factory=list)
    episodes: list[dict] = field(default_factory=list)

    @property
    def plan_statuses(self) -> list[RecordedStatus]:
        return [s for s in self.statuses if s.name == itf.PLAN_STATUS_NAME]


def read_lockstep_bag(path: str | Path, out: LockstepBag, read_own: Callable[[str, object], None]) -> None:
    """Fill ``out`` from the bag at ``path``: statuses, episodes (in order) and the plans'
    attributions here; every other message goes to ``read_own(topic, msg)``, which appends the
    non-empty plans to ``out.plans`` (they need ``attribution`` and ``attribution_available``)."""
    attributions = []
    for topic, _, msg in bag_messages(path, out.counts, out.msgtypes):
        if topic == itf.PLAN_ATTRIBUTION.name:
            label = msg.layout.dim[0].label if msg.layout.dim else ""
            attributions.append((np.asarray(msg.data, dtype=np.float64), not label.startswith("unavailable")))
        elif topic == itf.DIAGNOSTICS.name:
            for s in msg.status:
                out.statuses.append(RecordedStatus(0, s.name, itf.level_name(s.level), s.message,
                                                   {kv.key: kv.value for kv in s.values}))
        elif topic == itf.EPISODE.name:
            out.episodes.append(json.loads(msg.data))
        else:
            read_own(topic, msg)
    for plan, (values, available) in zip(out.plans, attributions):
        plan.attribution, plan.attribution_available = values, available
    out.episodes.sort(key=lambda e: e["episode"])
