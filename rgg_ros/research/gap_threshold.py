"""``rgg research gap-threshold``: Proposition 1 measured on labelled plans.

C is estimated on a calibration part of the normal plans (max, or a quantile, of the VE score norm
at t_hat); b and min Delta follow from Proposition 1; the test gap > b is then scored on the
remaining plans (held-out normal plans for type I, every artifact for type II). For comparison,
an empirical threshold (the 1 - delta quantile of the calibration gaps) is scored the same way.
The proposition is about the paper's gap, so the reduction is mean L2 over the whole plan in the
model's units whatever the other options say.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
import torch

from rgg_ros.evaluation.gap_detection import conditions_of
from rgg_ros.guidance.restoration_gap import (GapConfig, estimate_score_bound, proposition1,
                                              proposition1_dimension, restoration_gap, score_norms,
                                              t_hat_step, threshold_errors)


@dataclass(frozen=True)
class ThresholdConfig:
    delta: float = 0.05              # each error is bounded by 2 delta
    quantile: float = 1.0            # C as this quantile of the normal score norms (1 = the max)
    score_at: str = "clean"          # s_theta at the plan itself or at its perturbation
    calibration_fraction: float = 0.5  # normal plans that estimate C; the rest test type I

    def __post_init__(self):
        if not 0.0 < self.calibration_fraction < 1.0:
            raise ValueError(f"calibration_fraction must be in (0, 1), got {self.calibration_fraction}")


def proposition1_study(planner, x: torch.Tensor, artifact: np.ndarray, gap_cfg: GapConfig,
                       cfg: ThresholdConfig, split_seed: int, gap_seed: int, progress: bool = False) -> dict:
    """C, b, min Delta and the empirical errors of gap > b (and of an empirical threshold)."""
    gap_cfg = replace(gap_cfg, reduction="mean_l2", distance="whole", units="normalized")
    cond = conditions_of(x, planner.config.action_dim)
    normal = np.flatnonzero(~artifact)
    n_calib = int(round(cfg.calibration_fraction * len(normal)))
    calib = np.sort(np.random.default_rng(split_seed).permutation(normal)[:n_calib])
    test = np.setdiff1d(np.arange(len(x)), calib)
    norms = score_norms(planner.diffusion, x, cond, gap_cfg, at=cfg.score_at,
                        generator=torch.Generator().manual_seed(gap_seed)).numpy()
    C = estimate_score_bound(torch.from_numpy(norms[calib]), cfg.quantile)
    step = t_hat_step(planner.diffusion.n_timesteps, gap_cfg.t_hat)
    sigma = planner.diffusion.schedule.sigma(step)
    d = proposition1_dimension(x.shape[1], cond, gap_cfg, planner.config.observation_dim)
    b, min_delta = proposition1(d, sigma, C, cfg.delta)
    gaps = restoration_gap(planner.diffusion, x, cond, gap_cfg, torch.Generator().manual_seed(gap_seed),
                           progress=progress).numpy()
    b_empirical = float(np.quantile(gaps[calib], 1.0 - cfg.delta))
    test_normal = test[~artifact[test]]
    return {
        "gap_config": gap_cfg.to_dict(), "threshold_config": asdict(cfg), "d": d, "t_hat_step": step,
        "sigma_t_hat": sigma, "C": C, "b": b, "min_Delta": min_delta,
        "n_calibration": len(calib), "n_test": len(test),
        "errors_at_b": threshold_errors(gaps[test], artifact[test], b),
        "assumption": {
            "normal_test_score_norm_le_C": _mean_or_none(norms[test_normal] <= C),
            "artifact_score_norm_ge_C_plus_min_Delta": _mean_or_none(norms[artifact] >= C + min_delta),
            "score_norm_median": {"normal": _median_or_none(norms[~artifact]),
                                  "artifact": _median_or_none(norms[artifact])}},
        "gap_median": {"normal": _median_or_none(gaps[~artifact]), "artifact": _median_or_none(gaps[artifact])},
        "b_empirical": b_empirical,
        "b_empirical_note": "the (1 - delta) quantile of the calibration normal plans' gaps (not Proposition 1)",
        "errors_at_b_empirical": threshold_errors(gaps[test], artifact[test], b_empirical),
    }


def _mean_or_none(flags: np.ndarray):
    return float(np.mean(flags)) if len(flags) else None


def _median_or_none(values: np.ndarray):
    return float(np.median(values)) if len(values) else None
