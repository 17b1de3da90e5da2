"""Run whole Maze2D episodes with a policy and summarize returns (used for reference returns)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from sim_bridge.envs.maze2d import Maze2DEnv

Policy = Callable[[np.ndarray, np.ndarray, np.random.Generator], np.ndarray]


@dataclass
class EpisodeResult:
    seed: int
    episode_return: float
    normalized_score: float
    success: bool        # the ball was within the goal radius at some step
    wall_contact: bool   # the ball touched a wall at some step
    xy: np.ndarray       # (T+1, 2) executed positions


def run_episode(env: Maze2DEnv, policy: Policy, seed: int) -> EpisodeResult:
    obs = env.reset(seed=seed)
    rng = np.random.default_rng(seed + 1_000_003)
    xy = [obs[:2].copy()]
    ret, contact = 0.0, False
    while True:
        r = env.step(policy(obs, env.goal, rng))
        obs = r.observation
        ret += r.reward
        contact |= r.wall_contact
        xy.append(obs[:2].copy())
        if r.truncated:
            break
    return EpisodeResult(seed, ret, env.normalized_score(ret), ret > 0, contact, np.array(xy))


def random_policy(obs, goal, rng):
    return rng.uniform(-1.0, 1.0, 2)


def mean_se(values) -> tuple[float, float]:
    v = np.asarray(values, dtype=float)
    se = float(v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else 0.0
    return float(v.mean()), se
