"""How well each reading of the restoration gap tracks a domain's own measure of plan error.

    .venv/bin/python scripts/label_readings.py runs/labels/hopper-medium [--json out.json]

Reads a labelling folder (``rgg label``) whose chunks carry every restoration's distance
(``gap_distances``) and the domain's worst transition error (``worst_errors``, the locomotion
dynamics check) and prints, for the paper's mean L2, the official code's minimum squared distance
and the median, the Spearman rank correlation with the worst transition error (bootstrap 95% CI)
and the AUROC against the check's yes/no flag where both outcomes occur.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from rgg_ros.guidance.labelling import load_labels
from rgg_ros.guidance.restoration_gap import REDUCTIONS, reduce_samples
from rgg_ros.guidance.sample_quality import auroc, spearman

BOOTSTRAP = 1000


def spearman_ci(a: np.ndarray, b: np.ndarray, seed: int = 0) -> tuple[float, float]:
    rng = np.random.default_rng(seed)
    draws = [spearman(a[i], b[i]) for i in (rng.integers(0, len(a), len(a)) for _ in range(BOOTSTRAP))]
    return float(np.quantile(draws, 0.025)), float(np.quantile(draws, 0.975))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("labels")
    p.add_argument("--json", help="also write the readings here")
    args = p.parse_args()
    labels, manifest = load_labels(args.labels)
    if "gap_distances" not in labels or "worst_errors" not in labels:
        raise SystemExit(f"{args.labels}: chunks lack gap_distances / worst_errors (labelled before they were stored, "
                         f"or a domain without a graded check)")
    d = torch.from_numpy(labels["gap_distances"])
    errors, flags = labels["worst_errors"].astype(np.float64), labels["artifacts"].astype(bool)
    out = {"labels": args.labels, "plans": int(len(errors)), "restorations": int(d.shape[1]),
           "gap_config": manifest["gap_config"], "flagged_rate": float(flags.mean()),
           "worst_error_median": float(np.median(errors)), "readings": {}}
    print(f"{args.labels}: {len(errors)} plans, {d.shape[1]} restorations each, "
          f"check flags {100 * flags.mean():.1f}%, median worst transition error {np.median(errors):.3f}")
    for reduction in REDUCTIONS:
        gap = reduce_samples(d, reduction).numpy().astype(np.float64)
        lo, hi = spearman_ci(gap, errors)
        row = {"spearman_worst_error": spearman(gap, errors), "ci95": [lo, hi]}
        if 0 < flags.sum() < len(flags):
            row["auroc_flag"] = auroc(gap, flags)
        out["readings"][reduction] = row
        extra = f", AUROC vs flag {row['auroc_flag']:.3f}" if "auroc_flag" in row else ""
        print(f"  {reduction:10s} Spearman with worst error {row['spearman_worst_error']:.3f} "
              f"[{lo:.3f}, {hi:.3f}]{extra}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
