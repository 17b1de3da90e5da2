"""D4RL-style MuJoCo locomotion, the task as numbers (no simulator): each env's sizes, reference
returns, control step and D4RL's normalized score; the simulation is ``sim_bridge.envs.locomotion``.

The v5 models have D4RL's observation / action sizes (11/3, 17/6, 17/6) and its 1,000-step episodes.
Hopper and Walker2d terminate when the body falls (gymnasium's healthy checks, as D4RL's v2 envs);
HalfCheetah never terminates. A reset with a seed is deterministic: the same seed gives the same
initial state, and the same seed plus the same actions give the same episode.

The normalized score is D4RL's: 100 (R - R_random) / (R_expert - R_random), with D4RL's reference
returns, so scores read like the published tables.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

EPISODE_STEPS = 1000  # D4RL's and gymnasium's time limit for all three
DATASET_KINDS = ("medium", "medium-replay", "medium-expert")   # a locomotion env is <robot>-<kind>


@dataclass(frozen=True)
class LocomotionSpec:
    name: str              # our short name: hopper | walker2d | halfcheetah
    gym_id: str            # the gymnasium environment it drives
    observation_dim: int
    action_dim: int
    random_return: float   # D4RL's reference return of a uniformly random policy
    expert_return: float   # D4RL's reference return of its expert policy
    terminates: bool       # whether an episode can end before the time limit (falling)
    control_dt: float      # simulated seconds per step (MuJoCo's timestep x the env's frame skip)
    # gymnasium v5 clips the observed joint velocities of Hopper and Walker2d to +-10 (not
    # HalfCheetah's): a state built from joint_states must clip them the same way
    velocity_clip: float | None = None
    # qpos entries the observation leaves out, from the front (gymnasium's
    # exclude_current_positions_from_observation: the root's x for these three robots)
    hidden_positions: int = 1
    action_limit: float = 1.0   # |action| every actuator's ctrlrange accepts

    def normalized(self, episode_return: float | np.ndarray) -> float | np.ndarray:
        """100 (R - R_random) / (R_expert - R_random) with this spec's reference returns; a return
        that is not finite is refused."""
        r = np.asarray(episode_return, dtype=np.float64)
        if not np.all(np.isfinite(r)):
            raise ValueError(f"episode_return must be finite, got {episode_return!r}")
        score = 100.0 * (r - self.random_return) / (self.expert_return - self.random_return)
        return float(score) if score.ndim == 0 else score


LOCOMOTION_SPECS: dict[str, LocomotionSpec] = {
    "hopper": LocomotionSpec("hopper", "Hopper-v5", 11, 3, -20.272305, 3234.3, True, 0.008, 10.0),
    "walker2d": LocomotionSpec("walker2d", "Walker2d-v5", 17, 6, 1.629008, 4592.3, True, 0.008, 10.0),
    "halfcheetah": LocomotionSpec("halfcheetah", "HalfCheetah-v5", 17, 6, -280.178953, 12135.0, False, 0.05),
}


def locomotion_spec(name: str) -> LocomotionSpec:
    """The spec of ``name``; an unknown name is refused with the known ones."""
    if name not in LOCOMOTION_SPECS:
        raise ValueError(f"unknown locomotion env {name!r}; expected one of {sorted(LOCOMOTION_SPECS)}")
    return LOCOMOTION_SPECS[name]


def normalized_score(name: str, episode_return: float | np.ndarray) -> float | np.ndarray:
    """D4RL's normalized score: 0 is a random policy, 100 is D4RL's expert."""
    return locomotion_spec(name).normalized(episode_return)


def robot_of(env: str) -> str:
    """The robot of a locomotion env name (``hopper-medium-replay`` -> ``hopper``); ValueError naming
    the robots and dataset kinds for any other name."""
    robot, _, kind = str(env).partition("-")
    if robot not in LOCOMOTION_SPECS or kind not in DATASET_KINDS:
        raise ValueError(f"unknown locomotion env {env!r}; expected <robot>-<dataset> with robot one of "
                         f"{', '.join(LOCOMOTION_SPECS)} and dataset one of {', '.join(DATASET_KINDS)}")
    return robot
