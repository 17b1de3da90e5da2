"""Read a recorded block-stacking bag back: the executed states (joints and block poses), every
plan with its end-effector path and attribution, the planner's statuses and the episodes.

Plans and states are tied together by stamps: a plan's two parts (the arm's on
``plan_joint_trajectory``, the gripper's on ``plan_attach``) carry the stamp of the state it was
planned from; that state's ``joint_states`` and ``block_poses`` carry it too. What every
lockstep bag holds (statuses, episodes, attributions) is read by ``lockstep_reader``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rgg_ros.bags.lockstep_reader import LockstepBag, read_lockstep_bag
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import stacking_messages as sm
from rgg_ros.interface import topics as itf


@dataclass
class StackingPlan:
    stamp_ns: int                          # the stamp of the state it was planned from
    times_ns: np.ndarray                   # (K,) time_from_start of each knot
    positions: np.ndarray                  # (K, 11) planned joint angles, then attach values (0 if unrecorded)
    attribution: np.ndarray | None = None  # (K - 1,) where the planner had a gap predictor
    attribution_available: bool = False
    end_effector: np.ndarray | None = None  # (K, 3) the planned end effector (plan topic)


@dataclass
class StackingBag(LockstepBag):
    joints: np.ndarray = field(default_factory=lambda: np.zeros((0, sm.N_ARM_JOINTS)))     # (T, 7)
    block_positions: np.ndarray = field(default_factory=lambda: np.zeros((0, sm.N_BLOCKS, 3)))
    block_quaternions: np.ndarray = field(default_factory=lambda: np.zeros((0, sm.N_BLOCKS, 4)))
    plans: list[StackingPlan] = field(default_factory=list)

    def plan_steps(self) -> list[int | None]:
        """The control step each plan was made at (the index of its state), None if unrecorded."""
        index = {s: i for i, s in enumerate(self.state_stamps_ns.tolist())}
        return [index.get(p.stamp_ns) for p in self.plans]


def read_stacking_bag(path: str | Path) -> StackingBag:
    out = StackingBag()
    paths, joints, blocks, attach = {}, {}, {}, {}

    def read_own(topic, msg) -> None:
        if topic == itf.JOINT_STATES.name:
            names, q, _, stamp = lm.joint_state_arrays(msg)
            index = {n: i for i, n in enumerate(names)}
            if all(j in index for j in sm.ARM_JOINTS):
                joints[stamp] = q[[index[j] for j in sm.ARM_JOINTS]]
        elif topic == itf.PLAN_ATTACH.name and msg.points:
            t = sm.stacking_trajectory_arrays(msg)
            attach[t.stamp_ns] = np.asarray(t.positions, dtype=np.float64)
        elif topic == itf.BLOCK_POSES.name:
            pos, quat, stamp = sm.block_poses_arrays(msg)
            blocks[stamp] = (pos, quat)
        elif topic == itf.PLAN_JOINT_TRAJECTORY.name and msg.points:
            t = sm.stacking_trajectory_arrays(msg)
            out.plans.append(StackingPlan(t.stamp_ns, t.times_ns, np.asarray(t.positions, dtype=np.float64)))
        elif topic == itf.PLAN.name and msg.poses:
            paths[lm.stamp_to_ns(msg.header.stamp)] = sm.path_positions(msg)

    read_lockstep_bag(path, out, read_own)
    for plan in out.plans:
        plan.end_effector = paths.get(plan.stamp_ns)
        held = attach.get(plan.stamp_ns)
        if held is None or held.shape != (len(plan.positions), sm.N_BLOCKS):
            held = np.zeros((len(plan.positions), sm.N_BLOCKS))
        plan.positions = np.concatenate([plan.positions.reshape(len(held), -1)[:, :sm.N_ARM_JOINTS], held], axis=1)
    stamps = sorted(set(joints) & set(blocks))     # states with both halves recorded
    out.state_stamps_ns = np.asarray(stamps, dtype=np.int64)
    out.joints = np.asarray([joints[s] for s in stamps], dtype=np.float64).reshape(len(stamps), -1)
    out.block_positions = np.asarray([blocks[s][0] for s in stamps], dtype=np.float64).reshape(len(stamps), -1, 3)
    out.block_quaternions = np.asarray([blocks[s][1] for s in stamps], dtype=np.float64).reshape(len(stamps), -1, 4)
    return out
