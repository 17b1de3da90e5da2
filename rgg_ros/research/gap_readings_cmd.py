"""``rgg research gap-readings PLANS.npz``: more readings of the restoration gap by artifact AUROC.

rgg research gap-readings PLANS.npz [--bundle maze2d-large] [--seed S] [--out readings.json]
    Restores the plans of PLANS.npz (written by `rgg gaps --save-plans` or `rgg research
    gap-options --save-plans`) at t_hat 0.7 / 0.9 / 1.0 and prints the AUROC of each reading of
    `rgg_ros.research.gap_readings`, best first.
"""
from __future__ import annotations

import json

HELP = "more readings of the restoration gap (k worst transitions, quantiles, rank ensembles) by AUROC"


def add_arguments(p) -> None:
    p.add_argument("plans", help="plans .npz written by --save-plans")
    p.add_argument("--bundle", default="maze2d-large", help="the Diffuser bundle that drew the plans")
    p.add_argument("--seed", type=int, default=11, help="restoration noise")
    p.add_argument("--out", help="results JSON")
    p.add_argument("--threads", type=int, default=1)


def run(args) -> int:
    import numpy as np
    import torch

    from rgg_ros.evaluation.gap_detection import conditions_of, load_plans
    from rgg_ros.guidance.restoration_gap import GapConfig, restore_samples
    from rgg_ros.guidance.sample_quality import auroc
    from rgg_ros.planner import SamplerConfig
    from rgg_ros.planner_factory import load_planner
    from rgg_ros.research.gap_readings import T_HATS, ensembles_and_reference, readings

    torch.set_num_threads(args.threads)
    planner = load_planner(args.bundle, SamplerConfig("ddim", 8))
    plans = load_plans(args.plans)
    x = plans.normalized.float()
    cond = conditions_of(x, planner.config.action_dim)
    world = plans.world[..., :2].astype(np.float64)
    scores = {}
    for t_hat in T_HATS:
        r = restore_samples(planner.diffusion, x, cond, GapConfig(t_hat=t_hat),
                            torch.Generator().manual_seed(args.seed), progress=True)
        restored = planner.normalizer.unnormalize(r.numpy())[..., :2].astype(np.float64)
        scores |= {f"t_hat {t_hat}: {name}": v for name, v in readings(world, restored).items()}
    scores |= ensembles_and_reference(scores, world)
    art = plans.artifact
    table = sorted(((auroc(v, art), name) for name, v in scores.items()), reverse=True)
    print(f"{len(art)} plans, {int(art.sum())} crossing a wall; AUROC per reading:")
    for a, name in table:
        print(f"  {a:.3f}  {name}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"plans": args.plans, "seed": args.seed, "n_plans": len(art), "n_artifacts": int(art.sum()),
                       "auroc": {name: a for a, name in table}}, f, indent=1)
    return 0
