"""What planner_node publishes for a plan of a goal-less (closed-loop) domain, stamped with the
state the plan was made from. Locomotion: the planned joints as a JointTrajectory, the planned
torso as a Path (the inverted pendulum: its cart and pole). Block stacking: the planned arm joints
as a JointTrajectory, the planned attach values (the gripper's commands) as another over
``block<i>_attach``, the planned end effector (forward kinematics of the planned joints) as a Path. Names and the
control step come from the planner's domain; ``closed_loop_messages`` picks the family's builder."""
from __future__ import annotations

import numpy as np
from nav_msgs.msg import Path
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import pendulum_messages as pm
from rgg_ros.interface import stacking_messages as sm

def closed_loop_messages(domain):
    """The message builders of a closed-loop domain, its family's (``rgg_ros.families``); ValueError
    for a family without them, or a domain that cannot say what they need."""
    from rgg_ros.families import family_part

    return family_part(domain.family, "messages")(domain)


def _control_dt(domain) -> float:
    if domain.control_dt is None:
        raise ValueError(f"{domain.env}: the domain does not say its control step (control_dt)")
    return float(domain.control_dt)


class ClosedLoopMessages:
    """Message builders bound to one locomotion planner's domain (ValueError if the domain cannot
    say its joints or its control step)."""

    takes_goal = False     # a locomotion state is the whole task

    def __init__(self, domain):
        layout = domain.layout
        self.dt = _control_dt(domain)
        self.observations = tuple(layout.observations)
        self.joints = lm.JointLayout.of(layout.observations, layout.actions)
        self.velocity_clip = domain.spec.velocity_clip

    def state_from_joint_states(self, msg) -> lm.LabelledObservation:
        """The planned state of a JointState, joints matched by name (ValueError naming what is missing)."""
        return lm.observation_from_joint_state(msg, self.observations, self.velocity_clip)

    def trajectory(self, plan, frame_id: str, stamp_ns: int) -> JointTrajectory:
        return lm.plan_joint_trajectory(plan.states, plan.actions, self.joints, self.dt, frame_id, stamp_ns)

    def empty_trajectory(self, frame_id: str, stamp_ns: int) -> JointTrajectory:
        return lm.empty_joint_trajectory(self.joints, frame_id, stamp_ns)

    def path(self, plan, frame_id: str, stamp_ns: int) -> Path:
        """The planned torso in the x-z plane."""
        return lm.torso_path(plan.states, self.observations, self.dt, frame_id, stamp_ns)

    torso = path

    def markers(self, path: Path, values: np.ndarray, available: bool) -> MarkerArray:
        return lm.torso_markers(path, values, available)


class PendulumMessages(ClosedLoopMessages):
    """The inverted pendulum's: the locomotion builders (its JointTrajectory drives the cart), with
    the planned cart and pole as the Path."""

    def path(self, plan, frame_id: str, stamp_ns: int) -> Path:
        """The planned cart along x, the pole's angle as a rotation about y."""
        return pm.cart_path(plan.states, self.observations, self.dt, frame_id, stamp_ns)

    torso = path


class StackingMessages:
    """Message builders of the Kuka stacking domain. The end-effector path needs forward
    kinematics: the domain's own (a PyBullet client of the arm alone), used from the planning
    thread only, where the domain's checks use it too."""

    def __init__(self, domain):
        from rgg_ros.domains.base import Domain

        self.dt = _control_dt(domain)
        self.domain = domain
        # The conditional task's goal order (labelled on the observation) goes to the planner where
        # the domain takes a goal (it checks one); otherwise the plans are drawn without it.
        self.takes_goal = type(domain).check_goal is not Domain.check_goal
        names = tuple(domain.layout.observations)
        if len(names) < sm.N_ARM_JOINTS + sm.N_BLOCKS * sm.BLOCK_FIELDS:
            raise ValueError(f"{domain.env}: {len(names)} state values, stacking plans need 39")

    def joint_input(self, stamp_tolerance_ns: int = 0):
        """States from joint_states + block_poses (+ stacking_goal), planned once per executed plan."""
        from rgg_ros.interface.messages import NS_PER_S
        from rgg_ros.nodes.stacking_joint_input import JointInputSpec, StackingJointInput

        d = self.domain
        return StackingJointInput(JointInputSpec(
            d.env, tuple(d.layout.observations), int(d.plan_steps), int(d.plans_per_episode),
            round(self.dt * NS_PER_S), self.needs_goal, stamp_tolerance_ns))

    @property
    def needs_goal(self) -> bool:
        """Whether the domain plans only with a goal order (the conditional task)."""
        from rgg_ros.planner import PlanningInputError

        try:
            self.domain.check_goal(None)
        except PlanningInputError:
            return True
        return False

    def trajectory(self, plan, frame_id: str, stamp_ns: int) -> JointTrajectory:
        """The arm's joints only: what a joint_trajectory_controller takes."""
        return sm.plan_joint_trajectory(plan.states, plan.stride, self.dt, frame_id, stamp_ns)

    def empty_trajectory(self, frame_id: str, stamp_ns: int) -> JointTrajectory:
        return sm.empty_joint_trajectory(frame_id, stamp_ns)

    def attach(self, plan, frame_id: str, stamp_ns: int) -> JointTrajectory:
        """The gripper commands (the planned attach values), with the arm trajectory's stamp and times."""
        return sm.attach_trajectory(plan.states, plan.stride, self.dt, frame_id, stamp_ns)

    def empty_attach(self, frame_id: str, stamp_ns: int) -> JointTrajectory:
        return sm.empty_attach_trajectory(frame_id, stamp_ns)

    def path(self, plan, frame_id: str, stamp_ns: int) -> Path:
        """The planned end effector, one pose per knot."""
        positions, quaternions = end_effector_poses(self.domain, plan.states)
        return sm.end_effector_path(positions, quaternions, plan.stride * self.dt, frame_id, stamp_ns)

    def markers(self, path: Path, values: np.ndarray, available: bool) -> MarkerArray:
        return sm.end_effector_markers(path, values, available)


def end_effector_poses(domain, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, 3) positions and (K, 4) quaternions of the end effector at the planned joints."""
    return domain.kinematics.end_effector_poses(np.asarray(states, np.float64)[:, :sm.N_ARM_JOINTS])
