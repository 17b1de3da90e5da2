"""Seeded evaluation of a locomotion policy: episode returns and D4RL normalized scores."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rgg_ros.tasks.locomotion_spec import locomotion_spec, normalized_score
from sim_bridge.envs.locomotion import LocomotionEnv


@dataclass
class PolicyEvaluation:
    env: str
    seeds: list[int]
    returns: list[float]
    lengths: list[int]

    @property
    def return_mean(self) -> float:
        return float(np.mean(self.returns))

    @property
    def return_se(self) -> float:
        n = len(self.returns)
        return float(np.std(self.returns, ddof=1) / np.sqrt(n)) if n > 1 else 0.0

    @property
    def score_mean(self) -> float:
        return float(np.mean(normalized_score(self.env, np.asarray(self.returns))))

    @property
    def score_se(self) -> float:
        """The score is affine in the return, so its standard error is the return's, rescaled."""
        spec = locomotion_spec(self.env)
        return 100.0 * self.return_se / (spec.expert_return - spec.random_return)

    def to_json(self) -> dict:
        return {"env": self.env, "seeds": self.seeds, "returns": [round(r, 3) for r in self.returns],
                "lengths": self.lengths, "return_mean": round(self.return_mean, 3),
                "return_se": round(self.return_se, 3), "normalized_score_mean": round(self.score_mean, 3),
                "normalized_score_se": round(self.score_se, 3)}


def evaluate_policy(env_name: str, act, seeds: list[int], env: LocomotionEnv | None = None) -> PolicyEvaluation:
    """Run one full episode per seed with ``act(obs) -> action`` (deterministic policies give
    the same returns for the same seeds)."""
    if not seeds:
        raise ValueError("seeds must name at least one episode")
    own = env is None
    env = env or LocomotionEnv(env_name)
    returns, lengths = [], []
    for seed in seeds:
        obs, total, steps = env.reset(seed), 0.0, 0
        while True:
            r = env.step(act(obs))
            total, steps, obs = total + r.reward, steps + 1, r.observation
            if r.terminated or r.truncated:
                break
        returns.append(total)
        lengths.append(steps)
    if own:
        env.close()
    return PolicyEvaluation(env_name, [int(s) for s in seeds], returns, lengths)
