"""A Minari dataset of gymnasium's InvertedPendulum-v5, laid out as the official
``mujoco/invertedpendulum/<level>-v0`` (its id, env spec and spaces), from a scripted behaviour
policy: what a user with their own Minari dataset of a new task starts from.

The behaviour is a linear balancing controller (cart position, pole angle and their velocities
to a force) with Gaussian noise on every action. Without noise it balances for the whole time
limit from every seed we tried; the noise makes the data a "medium" one: the pole falls in some
episodes (measured, seeds 100-109: noise 1.0 balances 861 of 1,000 steps on average, noise 0.5 all
1,000). Written with minari's own API (``create_dataset_from_buffers``) under the given datasets
folder; a dataset already there under the id is replaced.
"""
from __future__ import annotations

import shutil
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rgg_ros.tasks.pendulum_spec import PENDULUM, PENDULUM_KINDS, PENDULUM_SPECS
from sim_bridge.data.minari_export import _minari_root, episode_buffers

GAINS = np.array([1.0, 10.0, 1.0, 1.5])   # force per (cart x, pole angle, cart velocity, pole velocity)
LEVEL_NOISE = {"medium": 1.0, "expert": 0.3}   # the behaviour's action noise std per level


def pendulum_minari_id(level: str) -> str:
    if level not in PENDULUM_KINDS:
        raise ValueError(f"unknown pendulum level {level!r}; expected one of {', '.join(PENDULUM_KINDS)}")
    return f"mujoco/{PENDULUM}/{level}-v0"


def behaviour_action(observation: np.ndarray, noise: float, rng: np.random.Generator) -> np.ndarray:
    """The controller's force, plus N(0, noise^2), clipped to the action space."""
    limit = PENDULUM_SPECS[PENDULUM].action_limit
    return np.clip([GAINS @ observation + rng.normal(0.0, noise)], -limit, limit).astype(np.float32)


@dataclass(frozen=True)
class Collected:
    arrays: dict            # D4RL keys plus next_observations
    episodes: int
    mean_return: float


def collect(steps: int, seed: int, noise: float) -> Collected:
    """Whole episodes until at least ``steps`` rows; episode i resets with seed + i."""
    from sim_bridge.envs.locomotion import LocomotionEnv

    if steps < 1:
        raise ValueError(f"steps must be >= 1, got {steps}")
    env = LocomotionEnv(PENDULUM)
    rng = np.random.default_rng(seed)
    rows = {k: [] for k in ("observations", "actions", "rewards", "terminals", "timeouts", "next_observations")}
    returns = []
    try:
        while len(rows["rewards"]) < steps:
            obs, ret = env.reset(seed + len(returns)), 0.0
            while True:
                action = behaviour_action(obs, noise, rng)
                step = env.step(action)
                for key, value in zip(rows, (obs, action, step.reward, step.terminated, step.truncated,
                                             step.observation)):
                    rows[key].append(value)
                ret += step.reward
                obs = step.observation
                if step.terminated or step.truncated:
                    break
            returns.append(ret)
    finally:
        env.close()
    dtypes = {"terminals": bool, "timeouts": bool}
    arrays = {k: np.asarray(v, dtype=dtypes.get(k, np.float32)) for k, v in rows.items()}
    return Collected(arrays, len(returns), float(np.mean(returns)))


def write_pendulum_minari(level: str, steps: int, seed: int, root: str | Path) -> tuple[str, Collected]:
    """Collect ``level``'s data and write it as ``mujoco/invertedpendulum/<level>-v0`` under
    ``root``; returns the dataset id and what was collected."""
    import minari

    dataset_id = pendulum_minari_id(level)
    spec = PENDULUM_SPECS[PENDULUM]
    data = collect(steps, seed, LEVEL_NOISE[level])
    root = Path(root).resolve()
    shutil.rmtree(root / dataset_id, ignore_errors=True)
    with _minari_root(root), warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=UserWarning, module="minari")   # no permalink / e-mail
        minari.create_dataset_from_buffers(
            dataset_id=dataset_id, buffer=episode_buffers(data.arrays), env=spec.gym_id, eval_env=spec.gym_id,
            algorithm_name=f"linear controller, action noise {LEVEL_NOISE[level]} (rgg_ros)", author="rgg_ros",
            ref_min_score=spec.random_return, ref_max_score=spec.expert_return,
            description=f"{spec.gym_id}, {data.episodes} episodes of a noisy linear balancing controller, seed {seed}")
    return dataset_id, data
