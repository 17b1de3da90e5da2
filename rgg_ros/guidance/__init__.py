"""Restoration gap, its baselines and the guidance built on it (paper secs. 3-4). Pure torch/numpy."""
from rgg_ros.guidance.restoration_gap import (
    GapConfig, estimate_score_bound, perturb, proposition1, restoration_gap, restore, restore_samples,
    score_norms,
)
from rgg_ros.guidance.sample_quality import (
    QualityConfig, RealManifold, auroc, bootstrap_auroc_ci, rarity_score, realism_score,
)

__all__ = [
    "GapConfig", "estimate_score_bound", "perturb", "proposition1", "restoration_gap", "restore",
    "restore_samples", "score_norms",
    "QualityConfig", "RealManifold", "auroc", "bootstrap_auroc_ci", "rarity_score", "realism_score",
]
