"""One locomotion episode stepped in lockstep with a planner (numpy and the simulator: no ROS).

At every control step the bridge publishes the state, waits for the plan made from it, checks the
plan's first action (``first_action``) and steps (``LockstepEpisode.apply``). A fall (the
simulator's termination) or ``max_steps`` ends the episode; ``result`` is its record: return,
D4RL normalized score, steps, whether it fell, and how often the planner did not deliver.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from sim_bridge.envs.locomotion import LocomotionEnv
from sim_bridge.plan_follower import InvalidPlan

# MuJoCo's names of the root's joints -> the planning layout's (which names the rest of a joint
# by MuJoCo's name without this suffix)
ROOT_NAMES = {"rootx": "root_x", "rootz": "root_z", "rooty": "root_angle"}
ROOT_VELOCITY_NAMES = {"root_x": "root_vx", "root_z": "root_vz", "root_angle": "root_vangle"}
JOINT_SUFFIX = "_joint"
VELOCITY_SUFFIX = "_vel"


def layout_joint_names(mujoco_names) -> tuple[str, ...]:
    """rootx, rootz, rooty, thigh_joint, ... -> root_x, root_z, root_angle, thigh, ..."""
    return tuple(ROOT_NAMES.get(n, n[:-len(JOINT_SUFFIX)] if n.endswith(JOINT_SUFFIX) else n) for n in mujoco_names)


def observation_names(joints, hidden_positions: int = 1) -> tuple[str, ...]:
    """gymnasium's observation: every position but the first ``hidden_positions`` (a robot's root x;
    none of the pendulum's), then every velocity."""
    velocities = tuple(ROOT_VELOCITY_NAMES.get(j, j + VELOCITY_SUFFIX) for j in joints)
    return tuple(joints[hidden_positions:]) + velocities


def first_action(efforts: list, action_dim: int, low: np.ndarray, high: np.ndarray) -> tuple[np.ndarray, bool]:
    """The action of a plan's first point, clipped to the action space, and whether it was clipped.
    InvalidPlan names the problem of a plan that must not be executed: no points, a point with the
    wrong number of torques, a value that is not finite."""
    if not efforts:
        raise InvalidPlan("the plan has no points")
    for i, e in enumerate(efforts):
        if len(e) != action_dim:
            raise InvalidPlan(f"point {i} carries {len(e)} torques (effort), the body has {action_dim} actuators")
    a = np.asarray(efforts, dtype=np.float64)
    if not np.isfinite(a).all():
        raise InvalidPlan(f"a planned torque is NaN or inf (point {int(np.argmax(~np.isfinite(a).all(axis=1)))})")
    action = np.clip(a[0], low, high)
    return action, bool(np.any(action != a[0]))


def check_joint_values(positions: list, velocities: list) -> None:
    """InvalidPlan if a planned joint position or velocity is NaN or inf: the planner is broken,
    whatever its torques say."""
    for what, rows in (("position", positions), ("velocity", velocities)):
        for i, row in enumerate(rows):
            if not np.isfinite(np.asarray(row, dtype=np.float64)).all():
                raise InvalidPlan(f"a planned joint {what} is NaN or inf (point {i})")


@dataclass
class EpisodeRecord:
    episode: int
    seed: int
    env: str
    episode_return: float = 0.0
    normalized_score: float = 0.0
    steps: int = 0
    fell: bool = False
    plans_applied: int = 0
    zero_actions: int = 0          # steps without a plan in time (a zero action was applied)
    clipped_actions: int = 0
    refused_plans: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


class LockstepEpisode:
    """``reset`` then ``apply(action)`` until ``done``."""

    def __init__(self, env: LocomotionEnv, env_name: str, index: int, seed: int, max_steps: int):
        self.env = env
        self.max_steps = max_steps
        self.record = EpisodeRecord(index, seed, env_name)
        self.observation = env.reset(seed)
        self.done = False

    @property
    def t(self) -> int:
        return self.record.steps

    def zero_action(self) -> np.ndarray:
        return np.zeros(self.env.spec.action_dim)

    def apply(self, action: np.ndarray) -> None:
        step = self.env.step(action)
        r = self.record
        r.episode_return += step.reward
        r.steps += 1
        self.observation = step.observation
        r.fell = bool(step.terminated)
        self.done = bool(step.terminated or step.truncated or r.steps >= self.max_steps)

    def result(self) -> EpisodeRecord:
        self.record.normalized_score = float(self.env.spec.normalized(self.record.episode_return))
        return self.record
