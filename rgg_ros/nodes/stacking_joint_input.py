"""A stacking planner's states from joint_states, block_poses and stacking_goal (no ROS graph).

The two halves of a state are paired by stamp (``StampSynchronizer``: equal stamps, or at most
``tolerance_ns`` apart); a paired state is planned where it starts one of its task's plans
(``PlanSchedule``: the task's first state, then one per executed plan), with that plan's control
step, so it is seeded as ``rgg eval`` seeds it. A task starts with each ``stacking_goal`` (its
stamp: the task's first state); the conditional task plans with its goal order (a state without
one is refused by name), the unconditional one uses only its stamp. Without any goal the first
state received starts the task. States between plans are not planned and get no result: they
are the arm executing the previous plan.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rgg_ros.interface import stacking_inputs as si
from rgg_ros.interface.locomotion_messages import LabelledObservation
from rgg_ros.interface.stamp_sync import StampSynchronizer
from rgg_ros.nodes.plan_schedule import PlanSchedule


@dataclass(frozen=True)
class StateToPlan:
    """A paired state that starts a plan: ``observation`` to plan, or ``refusal`` naming why not."""

    stamp_ns: int
    observation: LabelledObservation | None = None
    refusal: str | None = None


@dataclass(frozen=True)
class JointInputSpec:
    env: str
    names: tuple[str, ...]        # the domain's state names (39)
    plan_steps: int               # control steps a plan is executed for (128)
    plans_per_task: int           # plans of a task (3: one per block moved)
    control_dt_ns: int
    needs_goal: bool              # the domain plans only with a goal order (the conditional task)
    stamp_tolerance_ns: int = 0   # how far apart joint_states and block_poses of one state may be


class StackingJointInput:
    def __init__(self, spec: JointInputSpec):
        self.spec = spec
        self._pairs = StampSynchronizer(spec.stamp_tolerance_ns)
        self._schedule = PlanSchedule(spec.plan_steps * spec.control_dt_ns, spec.plans_per_task,
                                      (spec.control_dt_ns - 1) // 2)
        self._goal: np.ndarray | None = None    # the running task's order; None: no goal received

    def on_goal(self, msg) -> None:
        """A new task: its goal order (ValueError for a message that is no goal)."""
        goal = si.goal_from_msg(msg)
        self._goal = goal.order
        self._schedule.start_task(goal.stamp_ns)
        self._pairs.clear()     # its first state may have been paired under the previous task: again

    def on_joint_state(self, msg) -> StateToPlan | None:
        return self._paired(self._pairs.add_first(si.stamp_of(msg), msg))

    def on_block_poses(self, msg) -> StateToPlan | None:
        return self._paired(self._pairs.add_second(si.stamp_of(msg), msg))

    def clear(self) -> None:
        self._pairs.clear()
        self._schedule.start_task(None)
        self._goal = None

    def _paired(self, pair) -> StateToPlan | None:
        if pair is None:
            return None
        k = self._schedule.plan_index(pair.stamp_ns)
        if k is None:
            return None
        stamp = pair.stamp_ns
        try:
            values = si.state_from_messages(pair.first, pair.second)
        except ValueError as e:
            return StateToPlan(stamp, refusal=str(e))
        goal = None
        if self.spec.needs_goal:
            if self._goal is None or not len(self._goal):
                return StateToPlan(stamp, refusal=(
                    f"{self.spec.env} plans need the goal order (over ROS: on 'stacking_goal', a latched "
                    f"std_msgs/Int32MultiArray, bottom block first, e.g. [2, 0, 3, 1]); "
                    + ("none received" if self._goal is None else "the task's goal is empty")))
            goal = self._goal
        return StateToPlan(stamp, LabelledObservation(values, self.spec.names, stamp, k * self.spec.plan_steps, goal))
