"""Does the restoration gap detect a domain's artifacts, against realism and rarity?

    .venv/bin/python scripts/label_aurocs.py runs/labels/kuka-stacking --bundle runs/bundles/kuka-stacking \
        [--data data/kuka-stacking.npz] [--json out.json] \
        [--gap-bundle NAME=PATH ...] [--measure-reading READING ...]

Reads a labelling folder (``rgg label``: plans drawn from dataset states, each with its restoration
gap), scores every plan's realism and rarity against the real dataset windows (the paper's k-NN
manifold), re-runs the domain's artifact checks per kind where the domain has kinds, and prints
each metric's AUROC (bootstrap 95% interval) for detecting artifact plans, any kind and per kind.
Where the domain checks dynamics per transition (locomotion), an infeasible *first* transition (the
one the closed loop executes) is a kind of its own. ``--gap-bundle`` adds a gap predictor's reading
of each finished plan (G at t = 0) as a metric; ``--measure-reading`` measures the gap again with
another of the domain's named readings (one that restores without the planner's guide), so two
readings and their predictors are compared on the same plans.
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


def predicted_gaps(planner, x: torch.Tensor, named_bundles: list[str]) -> dict[str, np.ndarray]:
    """Each named gap predictor's reading of the finished plans (t = 0)."""
    from rgg_ros.guidance.gap_bundle import load_gap_predictor

    out = {}
    for item in named_bundles:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise SystemExit(f"--gap-bundle takes NAME=PATH, got {item!r}")
        predictor, _ = load_gap_predictor(path, planner)
        with torch.no_grad():
            out[f"G {name}"] = predictor(x, torch.zeros(len(x), dtype=torch.long)).numpy().astype(np.float64)
    return out


def measured_gaps(planner, x: torch.Tensor, readings: list[str], seed: int) -> dict[str, np.ndarray]:
    """The plans' gaps measured again with each named reading, the plans' own start inpainted."""
    from rgg_ros.guidance.restoration_gap import restoration_gap

    if not readings:
        return {}
    if planner.domain.has_goal:
        raise SystemExit("--measure-reading conditions on the plans' starts only: for start-conditioned "
                         "domains (locomotion)")
    a = planner.config.action_dim
    starts = planner.normalizer.unnormalize(x.numpy())[:, 0, a:]
    cond = planner.conditions(starts)
    out = {}
    for reading in readings:
        cfg = planner.domain.gap_config(reading)
        if cfg.restore_guide != "none":
            raise SystemExit(f"--measure-reading {reading}: this reading restores with the planner's guide; "
                             "label with it instead (rgg label --gap-reading)")
        gaps = restoration_gap(planner.diffusion, x, cond, cfg, torch.Generator().manual_seed(seed),
                               normalizer=planner.normalizer)
        out[f"gap {reading}"] = gaps.numpy().astype(np.float64)
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("labels")
    p.add_argument("--bundle", required=True, help="the Diffuser bundle the plans were drawn with")
    p.add_argument("--data", help="dataset (default: the domain's)")
    p.add_argument("--n-real", type=int, default=30_000)
    p.add_argument("--max-plans", type=int, default=None, help="score only the first N labelled plans")
    p.add_argument("--json", help="also write the readings here")
    p.add_argument("--gap-bundle", action="append", default=[], metavar="NAME=PATH",
                   help="a gap predictor of --bundle whose prediction at t = 0 is scored as 'G NAME'")
    p.add_argument("--measure-reading", action="append", default=[], metavar="READING",
                   help="measure the gap again with this named reading of the domain ('gap READING')")
    p.add_argument("--seed", type=int, default=0, help="seed of the restorations of --measure-reading")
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
    metrics.update(predicted_gaps(planner, x, args.gap_bundle))
    metrics.update(measured_gaps(planner, x, args.measure_reading, args.seed))
    artifacts = {"any": labels["artifacts"][:n].astype(bool)}
    world = planner.normalizer.unnormalize(x.numpy()).astype(np.float64)
    if hasattr(domain, "transition_errors"):
        a = planner.config.action_dim
        first = np.array([domain.transition_errors(w[:2, a:], w[:2, :a])[0] for w in world])
        artifacts["first transition"] = first > domain.dynamics.threshold
    if hasattr(domain, "artifact_kinds"):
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
