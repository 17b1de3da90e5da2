"""What planner_node publishes for a plan of a goal-less (closed-loop, locomotion) domain: the
planned joints as a JointTrajectory, the planned torso as a Path, both stamped with the state the
plan was made from. Names and the control step come from the planner's domain."""
from __future__ import annotations

from nav_msgs.msg import Path
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.interface import locomotion_messages as lm


class ClosedLoopMessages:
    """Message builders bound to one planner's domain (ValueError if the domain cannot say its
    joints or its control step)."""

    def __init__(self, domain):
        layout = domain.layout
        if domain.control_dt is None:
            raise ValueError(f"{domain.env}: the domain does not say its control step (control_dt)")
        self.observations = tuple(layout.observations)
        self.joints = lm.JointLayout.of(layout.observations, layout.actions)
        self.dt = float(domain.control_dt)

    def trajectory(self, plan, frame_id: str, stamp_ns: int) -> JointTrajectory:
        return lm.plan_joint_trajectory(plan.states, plan.actions, self.joints, self.dt, frame_id, stamp_ns)

    def empty_trajectory(self, frame_id: str, stamp_ns: int) -> JointTrajectory:
        return lm.empty_joint_trajectory(self.joints, frame_id, stamp_ns)

    def torso(self, plan, frame_id: str, stamp_ns: int) -> Path:
        return lm.torso_path(plan.states, self.observations, self.dt, frame_id, stamp_ns)
