"""Attribution maps of a gap predictor against the wall crossings of labelled plans.

rgg research attribution --bundle maze2d-large --from-plans plans.npz --out results/attribution/large.json
    For each attribution method (Grad-CAM, saliency, DeepLIFT): the transition-level AUROC of the
    map for crossing transitions within artifact plans, the pointing-game hit rate against chance,
    and a PNG of the first --figure-plans artifact plans coloured by attribution, crossings marked.
    Plans come from `rgg gaps --save-plans` (--from-plans) or are drawn from dataset start/goal
    pairs (--plans N --seed S).
"""
from __future__ import annotations

import json
from pathlib import Path

from rgg_ros.cli.dataset_source import add_dataset_arguments, ensure_dataset
from rgg_ros.planner_factory import load_planner

HELP = "do attribution maps point at the wall crossings? (AUROC, pointing game, figure)"


def add_arguments(p) -> None:
    p.add_argument("--bundle", default="maze2d-large")
    p.add_argument("--gap-bundle", help="gap predictor bundle (default <bundle>-gap)")
    p.add_argument("--from-plans", help="plans .npz written by `rgg gaps --save-plans`")
    p.add_argument("--plans", type=int, default=1000, help="plans to draw without --from-plans")
    p.add_argument("--seed", type=int, default=0)
    add_dataset_arguments(p, "start/goal pairs")
    p.add_argument("--methods", default="gradcam,saliency,deeplift")
    p.add_argument("--tolerance", type=int, default=1, help="pointing game: transitions either side")
    p.add_argument("--figure-plans", type=int, default=8)
    p.add_argument("--out", required=True)
    p.add_argument("--threads", type=int, default=1)


def _plans(args, planner):
    import numpy as np

    from rgg_ros.evaluation.gap_detection import dataset_start_goal_pairs, generate_plans, load_plans
    from sim_bridge.data.dataset_io import load_dataset

    if args.from_plans:
        return load_plans(args.from_plans)
    arrays, _ = load_dataset(ensure_dataset(planner.config.env, args.data, args.data_steps))
    starts, goals = dataset_start_goal_pairs(arrays, planner.domain.geometry, args.plans, np.random.default_rng(args.seed))
    return generate_plans(planner, starts, goals, args.seed)


def run(args) -> int:
    import torch

    from rgg_ros.research.attribution_study import (free_transitions, localization, plot_attribution_maps,
                                                      transition_attributions)
    from rgg_ros.guidance.attribution import ATTRIBUTIONS
    from rgg_ros.guidance.gap_bundle import default_gap_bundle

    torch.set_num_threads(args.threads)
    methods = [m.strip() for m in args.methods.split(",")]
    unknown = set(methods) - set(ATTRIBUTIONS)
    if unknown:
        raise ValueError(f"unknown attribution methods {sorted(unknown)}; expected some of {ATTRIBUTIONS}")
    planner = load_planner(args.bundle, gap_bundle=args.gap_bundle or default_gap_bundle(str(args.bundle)))
    plans = _plans(args, planner)
    if plans.normalized.shape[1:] != (planner.config.knots, planner.config.transition_dim):
        raise ValueError(f"plans of shape {tuple(plans.normalized.shape[1:])} do not fit bundle {args.bundle}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    artifact = plans.artifact
    result = {"bundle": str(args.bundle), "bundle_sha256": planner.bundle_id,
              "gap_bundle_sha256": planner.gap_bundle_id, "plans": int(len(artifact)),
              "artifact_plans": int(artifact.sum()), "methods": {}}
    for method in methods:
        maps, gaps = transition_attributions(planner.gap_predictor, plans.normalized, method)
        result["methods"][method] = localization(maps, plans.crossings, args.tolerance) | {
            "free_transitions": localization(free_transitions(maps), free_transitions(plans.crossings), args.tolerance)}
        pick = artifact.nonzero()[0][:args.figure_plans]
        png = out.with_name(f"{out.stem}_{method}.png")
        plot_attribution_maps(planner.config.env, plans.world[pick], maps[pick], plans.crossings[pick], gaps[pick],
                              png, title=f"{method} attribution of the gap predictor, {planner.config.env} artifacts")
        for where, r in (("all", result["methods"][method]), ("free", result["methods"][method]["free_transitions"])):
            print(f"{method} ({where} transitions): transition AUROC {r['transition_auroc']:.3f}, pointing game "
                  f"{r['pointing_hit_rate']:.2f} (chance {r['pointing_chance']:.2f}) over {r['artifact_plans']} "
                  f"artifact plans" if r["artifact_plans"] else f"{method} ({where}): no artifact plans")
        print(f"  figure {png}")
    out.write_text(json.dumps(result, indent=1))
    print(f"wrote {out}")
    return 0
