"""``rgg research train-gap-predictor``: `rgg train gap-predictor` with the study's deviations.

--low-t-fraction F   draw that share of each batch from t < T/8, where RGG's selection reads G
                     (paper: 0, uniform t)
--train-backbone     fine-tune the copied time MLP and down path too (paper: frozen)
--target crossing    regress the map's wall-crossing label (1 if the plan crosses a wall) instead
                     of the gap: a diagnostic of what the network can rank, not RGG
"""
from __future__ import annotations

from rgg_ros.cli.train_cmd import GAP_TARGETS, add_gap_predictor_arguments, run_gap_predictor

HELP = "train a gap predictor with the study's deviations (low-t batches, trainable backbone, crossing label)"
STUDY_TARGETS = GAP_TARGETS + ("crossing",)


def add_arguments(p) -> None:
    add_gap_predictor_arguments(p, STUDY_TARGETS)
    p.add_argument("--low-t-fraction", type=float, default=0.0,
                   help="share of each batch drawn from t < T/8 (deviation; paper: 0, uniform t)")
    p.add_argument("--train-backbone", action="store_true",
                   help="fine-tune the copied down path too (deviation; paper: frozen)")


def run(args) -> int:
    return run_gap_predictor(args, low_t_fraction=args.low_t_fraction, train_backbone=args.train_backbone)
