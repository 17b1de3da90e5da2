"""Readings of the restoration gap that ``GapConfig`` does not offer (``rgg research gap-readings``).

From one set of restorations (10 per plan at each t_hat), in world position units: the mean of the
k worst transitions, the worst transition of the expected error, the per-knot standardized worst
transition (z-scored over the plans), the maximum or 75% quantile over samples, and rank ensembles
over t_hat; the longest knot-to-knot jump is kept as a non-gap reference.
"""
from __future__ import annotations

import numpy as np

T_HATS = (0.7, 0.9, 1.0)
WORST_K = (2, 3, 5)
SAMPLE_QUANTILE = 0.75
Z_EPS = 1e-6  # keeps the z-score finite at knots whose error never varies (inpainted ends)


SHIPPED_READING = "worst transition (shipped reading)"


def average_rank(v: np.ndarray) -> np.ndarray:
    return np.argsort(np.argsort(v)).astype(np.float64)


def readings(world: np.ndarray, restored: np.ndarray) -> dict[str, np.ndarray]:
    """world (B, K, 2) plan positions; restored (B, S, K, 2): one score per plan for each reading."""
    err = restored - world[:, None]
    per_knot = (err ** 2).sum(-1)
    per_transition = np.sqrt(per_knot[..., 1:] + per_knot[..., :-1])       # (B, S, K-1)
    expected = per_transition.mean(1)                                       # (B, K-1)
    worst = np.sort(per_transition, -1)
    out = {SHIPPED_READING: per_transition.max(-1).mean(1),
           "worst transition of the expected error": expected.max(-1),
           "whole plan": np.sqrt(per_knot.sum(-1)).mean(1),
           "worst transition, z-scored per knot":
               ((expected - expected.mean(0)) / (expected.std(0) + Z_EPS)).max(-1),
           "worst transition, max over samples": per_transition.max(-1).max(1),
           f"worst transition, {SAMPLE_QUANTILE:.0%} quantile over samples":
               np.quantile(per_transition.max(-1), SAMPLE_QUANTILE, axis=1)}
    for k in WORST_K:
        out[f"mean of the {k} worst transitions"] = worst[..., -k:].mean(-1).mean(1)
    return out




def ensembles_and_reference(scores: dict[str, np.ndarray], world: np.ndarray) -> dict[str, np.ndarray]:
    """Rank ensembles of the shipped reading over t_hat, and the longest jump (not a gap) for reference."""
    def shipped(t):
        return average_rank(scores[f"t_hat {t}: {SHIPPED_READING}"])

    return {"rank ensemble t_hat 0.9 + 1.0": shipped(0.9) + shipped(1.0),
            "rank ensemble t_hat 0.7 + 0.9 + 1.0": sum(shipped(t) for t in T_HATS),
            "(reference, not a gap) longest knot-to-knot jump":
                np.linalg.norm(np.diff(world, axis=1), axis=-1).max(-1)}
