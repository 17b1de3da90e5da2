"""Selection among Diffuser's unguided samples: by realism or rarity (the paper's appendix
baselines) or by the measured restoration gap.

Realism and rarity need the real data at planning time: the k-NN hyperspheres of real dataset
windows (``sample_quality.RealManifold``) score every candidate, and the planner keeps the most
real (highest realism score), the most common (lowest rarity score) or the closest (lowest mean
distance to its k nearest real windows, ``knn``: not in the paper) one. ``gap-rank`` keeps the
candidate with the lowest restoration gap itself (eq. restoration gap, ``GapConfig``): no data
and no gap predictor, at the price of restoring every candidate (about 0.6 s for 8 Large plans
on one core). ``batch-gap`` keeps the candidate with the lowest restoration gap at t_hat = 1 read
against the other candidates of the same call (``batch_restoration_gap``): the same idea for free,
no restoration and no network call. No guidance in any of them.
"""
from __future__ import annotations

import numpy as np
import torch

from rgg_ros.data.windows import WindowSampler
from rgg_ros.diffuser_model import conditions_at, inpainting_conditions
from rgg_ros.guidance.restoration_gap import GapConfig, batch_restoration_gap, restoration_gap
from rgg_ros.guidance.sample_quality import QualityConfig, RealManifold, badness, real_windows, window_features

RANKINGS = ("realism", "rarity", "knn")
SCORE_KEY = {"realism": "realism", "rarity": "rarity", "knn": "knn_distance"}  # RealManifold.scores keys
GAP_RANKING = "gap-rank"
BATCH_GAP_RANKING = "batch-gap"


def fit_real_manifold(arrays: dict, knots: int, stride: int, normalizer, cfg: QualityConfig = QualityConfig(),
                      progress: bool = False, sampler=None, action_dim: int = 0) -> RealManifold:
    """k-NN hyperspheres of up to cfg.n_real real dataset windows shaped like the plans (cut by
    ``sampler``, a domain's training windows; default Maze2D's goal segments). Windows of a model
    that plans actions are read on their observations, as the candidates are (``action_dim``)."""
    if sampler is None:
        sampler = WindowSampler(arrays["observations"], arrays["infos/goal"], arrays["timeouts"], knots, stride)
    real = real_windows(sampler, normalizer, cfg.n_real, cfg.real_seed)[..., action_dim:]
    return RealManifold(window_features(real, cfg.features), cfg, progress)


class QualityRanker:
    """Ranks normalized candidate plans by one of the real-manifold scores (lower badness wins)."""

    def __init__(self, manifold: RealManifold, score: str, action_dim: int = 0):
        if score not in RANKINGS:
            raise ValueError(f"unknown ranking score {score!r}; expected one of {RANKINGS}")
        self.manifold = manifold
        self.score = score
        self.action_dim = action_dim

    def badness(self, x: torch.Tensor, group_size: int | None = None) -> np.ndarray:
        """(N,) badness of normalized plans (N, K, C); the planner keeps the argmin.
        ``group_size`` (candidates per task) does not matter: each plan is scored alone."""
        feats = window_features(x[..., self.action_dim:].detach(), self.manifold.cfg.features)
        key = SCORE_KEY[self.score]
        return badness(key, self.manifold.scores(feats)[key])


class GapRanker:
    """Ranks normalized candidates by their measured restoration gap (lower wins).

    The gap's noise is seeded the same way for every call, so a plan is ranked deterministically.
    """

    score = GAP_RANKING

    def __init__(self, diffusion, cfg: GapConfig = GapConfig(), seed: int = 0, normalizer=None,
                 condition_knots=None):
        """``condition_knots``: the knots the candidates were inpainted at (default Maze2D's start
        and goal; a domain's ``condition_knots(K).values()``)."""
        self.diffusion = diffusion
        self.cfg = cfg
        self.seed = seed
        self.normalizer = normalizer
        self.condition_knots = condition_knots

    def badness(self, x: torch.Tensor, group_size: int | None = None) -> np.ndarray:
        x = x.detach()
        # restored under the conditions the candidates were drawn with
        cond = inpainting_conditions(x, self.diffusion.action_dim) if self.condition_knots is None else \
            conditions_at(x, self.condition_knots, self.diffusion.action_dim)
        gaps = restoration_gap(self.diffusion, x, cond, self.cfg, torch.Generator().manual_seed(self.seed),
                               normalizer=self.normalizer)
        return gaps.numpy().astype(np.float64)


class BatchGapRanker:
    """Ranks each task's candidates by the gap at t_hat = 1 against its other candidates (lower wins).

    x holds consecutive groups of ``group_size`` candidates, one group per start/goal pair (the
    planner's layout); no network call, so it costs about nothing beside the sampling.
    """

    score = BATCH_GAP_RANKING

    def __init__(self, cfg: GapConfig = GapConfig(), action_dim: int = 0):
        self.cfg = cfg
        self.action_dim = action_dim

    def badness(self, x: torch.Tensor, group_size: int | None = None) -> np.ndarray:
        x = x.detach()
        group_size = len(x) if group_size is None else group_size
        if group_size < 2 or len(x) % group_size:
            raise ValueError(f"batch-gap needs groups of >= 2 candidates; got {len(x)} plans in groups of {group_size}")
        groups = x.reshape(-1, group_size, *x.shape[1:])
        return torch.cat([batch_restoration_gap(g, self.cfg, self.action_dim) for g in groups]).numpy().astype(np.float64)
