"""Does the restoration gap detect a domain's artifacts, against realism and rarity?

    .venv/bin/python scripts/label_aurocs.py runs/labels/kuka-stacking --bundle runs/bundles/kuka-stacking \
        [--data data/kuka-stacking.npz] [--json out.json]

Reads a labelling folder (``rgg label``: plans drawn from dataset states, each with its restoration
gap), scores every plan's realism and rarity against the real dataset windows (the paper's k-NN
manifold), re-runs the domain's artifact checks per kind where the domain has kinds, and prints
each metric's AUROC (bootstrap 95% interval) for detecting artifact plans, any kind and per kind.
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from rgg_ros.evaluation.gap_detection import detection_aurocs, fit_real_manifold, quality_scores
from rgg_ros.guidance.labelling import load_labels
from rgg_ros.guidance.sample_quality import QualityConfig
from rgg_ros.planner_factory import make_planner
from rgg_ros.planner_config import PlannerConfig


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("labels")
    p.add_argument("--bundle", required=True, help="the Diffuser bundle the plans were drawn with")
    p.add_argument("--data", help="dataset (default: the domain's)")
    p.add_argument("--n-real", type=int, default=30_000)
    p.add_argument("--max-plans", type=int, default=None, help="score only the first N labelled plans")
    p.add_argument("--json", help="also write the readings here")
    args = p.parse_args()
    torch.set_num_threads(1)
    labels, _ = load_labels(args.labels)
    planner = make_planner(args.bundle, PlannerConfig(method="diffuser"), gap_bundle=None)
    domain = planner.domain
    n = len(labels["gaps"]) if args.max_plans is None else min(args.max_plans, len(labels["gaps"]))
    x = torch.as_tensor(labels["plans"][:n])
    arrays = domain.load_dataset(args.data or domain.default_dataset())
    manifold = fit_real_manifold(planner, arrays, QualityConfig(n_real=args.n_real))
    quality, _ = quality_scores(manifold, x, planner.config.action_dim)
    metrics = {"restoration_gap": labels["gaps"][:n].astype(np.float64), "realism": quality["realism"],
               "rarity": quality["rarity"]}
    artifacts = {"any": labels["artifacts"][:n].astype(bool)}
    if hasattr(domain, "artifact_kinds"):
        world = planner.normalizer.unnormalize(x.numpy()).astype(np.float64)
        kinds = [domain.artifact_kinds(w) for w in world]
        for kind in kinds[0]:
            artifacts[kind] = np.array([k[kind].any() for k in kinds])
    out = {"labels": args.labels, "plans": n, "rates": {k: float(v.mean()) for k, v in artifacts.items()},
           "auroc": {k: detection_aurocs(metrics, v) for k, v in artifacts.items()}}
    print(f"{n} plans from {args.labels}")
    for kind, aurocs in out["auroc"].items():
        cells = ", ".join(f"{m} {a['value']:.3f} [{a['ci95'][0]:.3f}, {a['ci95'][1]:.3f}]" if a else f"{m} n/a"
                          for m, a in aurocs.items())
        print(f"  {kind:14s} rate {100 * out['rates'][kind]:5.1f}%  AUROC {cells}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
