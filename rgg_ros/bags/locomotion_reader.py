"""Read a recorded locomotion bag back: the executed states, every plan, the planner's statuses
and the episodes.

Plans and states are tied together by stamps: a plan carries the stamp of the state it was
planned from, and each state's joint_states message has that stamp. What every lockstep bag
holds (statuses, episodes, attributions) is read by ``lockstep_reader``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rgg_ros.bags.lockstep_reader import LockstepBag, read_lockstep_bag
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import topics as itf


@dataclass
class LocomotionPlan:
    stamp_ns: int                       # the stamp of the state it was planned from
    joint_names: tuple[str, ...]
    positions: np.ndarray               # (K, J) planned joint angles
    velocities: np.ndarray              # (K, J)
    efforts: np.ndarray                 # (K, J) planned torques
    attribution: np.ndarray | None = None   # (K - 1,) where the planner had a gap predictor
    attribution_available: bool = False
    torso: np.ndarray | None = None     # (K, 3) planned torso x (from the start state), z, pitch


@dataclass
class LocomotionBag(LockstepBag):
    joint_names: tuple[str, ...] = ()
    qpos: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))   # (T, joints) every executed state
    qvel: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    plans: list[LocomotionPlan] = field(default_factory=list)

    def plan_at(self) -> dict[int, LocomotionPlan]:
        """Plans by the stamp of the state they were planned from."""
        return {p.stamp_ns: p for p in self.plans}


def read_locomotion_bag(path: str | Path) -> LocomotionBag:
    out = LocomotionBag()
    stamps, qpos, qvel, torsos = [], [], [], {}

    def read_own(topic, msg) -> None:
        if topic == itf.JOINT_STATES.name:
            names, q, v, stamp = lm.joint_state_arrays(msg)
            out.joint_names = names
            stamps.append(stamp)
            qpos.append(q)
            qvel.append(v)
        elif topic == itf.PLAN_JOINT_TRAJECTORY.name and msg.points:
            t = lm.joint_trajectory_arrays(msg)
            out.plans.append(LocomotionPlan(t.stamp_ns, t.joint_names, np.asarray(t.positions),
                                            np.asarray(t.velocities), np.asarray(t.efforts)))
        elif topic == itf.PLAN.name and msg.poses:
            torsos[lm.stamp_to_ns(msg.header.stamp)] = lm.path_xz_pitch(msg)

    read_lockstep_bag(path, out, read_own)
    for plan in out.plans:
        plan.torso = torsos.get(plan.stamp_ns)
    order = np.argsort(np.asarray(stamps, dtype=np.int64), kind="stable")
    out.state_stamps_ns = np.asarray(stamps, dtype=np.int64)[order]
    out.qpos = np.asarray(qpos, dtype=np.float64).reshape(len(stamps), -1)[order]
    out.qvel = np.asarray(qvel, dtype=np.float64).reshape(len(stamps), -1)[order]
    return out
