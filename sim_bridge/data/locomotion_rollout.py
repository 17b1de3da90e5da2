"""Roll a behaviour policy out in a locomotion simulator for a fixed number of steps.

Episodes run to a fall (``terminals``) or the 1,000-step limit (``timeouts``); the last row is
marked a time-out where the step budget cuts an episode. Each episode's reset seed and every
sampled action come from one generator seeded with ``seed``, so (policy, steps, seed) fixes the
bytes.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from rgg_ros.tasks.locomotion_spec import normalized_score
from sim_bridge.envs.locomotion import LocomotionEnv

RESET_SEED_RANGE = 2**31
BAR_UPDATE_EVERY = 2000


@dataclass
class RolloutStats:
    steps: int
    episodes: int            # complete episodes (fell or timed out); a cut last episode is not counted
    return_mean: float       # over complete episodes (NaN when none completed)
    normalized_score_mean: float
    falls: int
    seconds: float

    @property
    def steps_per_second(self) -> float:
        return self.steps / max(self.seconds, 1e-9)

    def to_json(self) -> dict:
        def r(x):
            return None if not np.isfinite(x) else round(float(x), 3)

        return {"steps": self.steps, "episodes": self.episodes, "return_mean": r(self.return_mean),
                "normalized_score_mean": r(self.normalized_score_mean), "falls": self.falls,
                "steps_per_second": round(self.steps_per_second, 1)}


def rollout_policy(env_name: str, act, steps: int, seed: int, sample: bool, progress: bool = True,
                   desc: str | None = None) -> tuple[dict[str, np.ndarray], RolloutStats]:
    """``act(obs, rng_or_None) -> action``; ``sample`` passes the generator (stochastic policy)."""
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    env = LocomotionEnv(env_name)
    spec = env.spec
    rng = np.random.default_rng(seed)
    obs = np.empty((steps, spec.observation_dim), np.float32)
    nxt = np.empty((steps, spec.observation_dim), np.float32)
    act_log = np.empty((steps, spec.action_dim), np.float32)
    rew = np.empty(steps, np.float32)
    terminals = np.zeros(steps, bool)
    timeouts = np.zeros(steps, bool)
    returns, falls, episode_return = [], 0, 0.0

    t0 = time.perf_counter()
    o = env.reset(int(rng.integers(RESET_SEED_RANGE)))
    bar = tqdm(total=steps, desc=desc or f"rollout {env_name}", unit="step", disable=not progress, mininterval=0.5)
    for i in range(steps):
        a = np.asarray(act(o, rng if sample else None), dtype=np.float64)
        r = env.step(a)
        obs[i], act_log[i], rew[i], nxt[i] = o, a, r.reward, r.observation
        episode_return += r.reward
        o = r.observation
        if r.terminated or r.truncated:
            terminals[i], timeouts[i] = r.terminated, r.truncated and not r.terminated
            falls += r.terminated
            returns.append(episode_return)
            episode_return = 0.0
            if i + 1 < steps:
                o = env.reset(int(rng.integers(RESET_SEED_RANGE)))
        if (i + 1) % BAR_UPDATE_EVERY == 0:
            bar.update(BAR_UPDATE_EVERY)
    bar.update(steps - bar.n)
    bar.close()
    if not (terminals[-1] or timeouts[-1]):
        timeouts[-1] = True   # the step budget cut this episode
    env.close()
    mean = float(np.mean(returns)) if returns else float("nan")
    score = float(normalized_score(env_name, mean)) if returns else float("nan")
    arrays = {"observations": obs, "actions": act_log, "rewards": rew, "terminals": terminals,
              "timeouts": timeouts, "next_observations": nxt}
    return arrays, RolloutStats(steps, len(returns), mean, score, falls, time.perf_counter() - t0)
