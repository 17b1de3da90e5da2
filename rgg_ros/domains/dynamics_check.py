"""Dynamic infeasibility of planned locomotion transitions, judged by the simulator itself.

A planned transition (s_h, a_h, s_{h+1}) is checked by putting the simulator in s_h, applying a_h
for one control step and comparing the state it reaches with the planned s_{h+1}. The error is the
L2 norm over observation dimensions, each divided by its standard deviation in the dataset (so
joint angles and velocities count alike). A transition is infeasible when the error exceeds a
threshold measured on dataset transitions: ``THRESHOLD_FRACTION`` of the median one-step change
of the data's own states (a plan whose next state is off by half of what a typical step moves is
not a plan the body can follow). The check's own error on real transitions (its noise floor: the
observation omits the x position, which the dynamics do not depend on, and clips velocities) is
measured beside it: it is ~1e-7 wherever no velocity was clipped, and reaches the threshold's
order only on the ~10% of Hopper rows whose observation clipped a velocity at +-10.

MuJoCo and gymnasium are imported only when a simulator is made.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

THRESHOLD_FRACTION = 0.5       # infeasible above this fraction of the median dataset step
MEASURE_TRANSITIONS = 2000     # dataset transitions the threshold is measured on
NOISE_FLOOR_QUANTILE = 0.99    # the check's error on real transitions, reported at this quantile
MEASURE_SEED = 0


@dataclass(frozen=True)
class DynamicsScale:
    """What the check compares with, measured on one dataset."""

    std: tuple                 # per observation dimension, the dataset's standard deviation
    threshold: float           # a transition is infeasible above this error
    median_step: float         # median error between consecutive dataset states (the scale)
    noise_floor: float         # NOISE_FLOOR_QUANTILE of the check's error on dataset transitions
    noise_median: float        # the median of that error
    transitions: int           # how many transitions it was measured on

    def to_dict(self) -> dict:
        return asdict(self) | {"std": list(self.std)}


def dynamic_error(reached: np.ndarray, planned: np.ndarray, std) -> np.ndarray:
    """||(s_reached - s_planned) / std||_2 over the last axis: how far a planned next state lies
    from the one the simulator reaches, in dataset standard deviations."""
    return np.linalg.norm((np.asarray(reached) - np.asarray(planned)) / np.asarray(std), axis=-1)


class OneStepSimulator:
    """A simulator that can be put in any observed state and stepped once (for the check)."""

    def __init__(self, robot: str):
        """``robot``: a body of ``rgg_ros.tasks.mujoco_specs`` (hopper, invertedpendulum, ...)."""
        from rgg_ros.tasks.mujoco_specs import mujoco_spec
        from sim_bridge.envs.locomotion import make_gym_env # MuJoCo: only when a check is made

        self._hidden = mujoco_spec(robot).hidden_positions
        self._env = make_gym_env(robot)
        self._env.reset(seed=0)
        self._sim = self._env.unwrapped
        self._nq = int(self._sim.model.nq)
        self._low = self._env.action_space.low
        self._high = self._env.action_space.high

    def next_observation(self, observation: np.ndarray, action: np.ndarray) -> np.ndarray:
        """The observation one control step after ``observation`` under ``action``. A locomotion
        observation omits the root's x position; the dynamics do not depend on it, so it is set to 0."""
        obs = np.asarray(observation, dtype=np.float64)
        shown = self._nq - self._hidden
        qpos = np.concatenate([np.zeros(self._hidden), obs[:shown]])
        qvel = obs[shown:]
        self._sim.set_state(qpos, qvel)
        # the physics of env.step and the observation it returns, without its reward and
        # termination terms (a third of a check's time, and the check reads neither)
        self._sim.do_simulation(np.clip(np.asarray(action, dtype=np.float64), self._low, self._high),
                                self._sim.frame_skip)
        return np.asarray(self._sim._get_obs(), dtype=np.float64)

    def next_observations(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return np.stack([self.next_observation(o, a) for o, a in zip(observations, actions)])

    def close(self) -> None:
        self._env.close()


def measure_dynamics_scale(sim: OneStepSimulator, arrays: dict, n: int = MEASURE_TRANSITIONS,
                           fraction: float = THRESHOLD_FRACTION, seed: int = MEASURE_SEED) -> DynamicsScale:
    """The check's scale and threshold from ``n`` random transitions of a dataset (D4RL keys plus
    ``next_observations``)."""
    obs = np.asarray(arrays["observations"], dtype=np.float64)
    std = obs.std(axis=0)
    std = np.where(std > 0, std, 1.0)
    rows = np.random.default_rng(seed).choice(len(obs), size=min(n, len(obs)), replace=False)
    nxt = np.asarray(arrays["next_observations"], dtype=np.float64)[rows]
    reached = sim.next_observations(obs[rows], np.asarray(arrays["actions"], dtype=np.float64)[rows])
    median_step = float(np.median(dynamic_error(nxt, obs[rows], std)))
    noise = dynamic_error(reached, nxt, std)
    return DynamicsScale(std=tuple(float(s) for s in std), threshold=fraction * median_step,
                         median_step=median_step, noise_floor=float(np.quantile(noise, NOISE_FLOOR_QUANTILE)),
                         noise_median=float(np.median(noise)), transitions=int(len(rows)))


def plan_dynamic_errors(sim: OneStepSimulator, states: np.ndarray, actions: np.ndarray, std) -> np.ndarray:
    """(K - 1,) errors of a plan's transitions: s_{h+1} planned vs reached from s_h under a_h."""
    reached = sim.next_observations(states[:-1], actions[:-1])
    return dynamic_error(reached, states[1:], std)
