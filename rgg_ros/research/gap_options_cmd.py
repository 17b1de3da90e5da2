"""Which reading of the restoration gap detects wall-crossing plans best?

rgg research gap-options --bundle maze2d-large --plans N --seed S --out options.json
    Every combination of the gap's open options (t_hat, MC samples, restoring sampler, dims,
    distance, units, reduction) by AUROC on one set of plans; Spearman's rho of each fast restore
    against the full DDPM restore of the same options; realism / rarity / k-NN baselines in both
    feature spaces and the start-goal path length. Choose on one seed, report on another
    (`rgg gaps` with the chosen options).
"""
from __future__ import annotations

from dataclasses import replace

from rgg_ros.cli.gap_plans import (add_plan_arguments, format_auroc, gap_config, header, load_gap_plans,
                                   quality_config, save_plans_file, write_json)

HELP = "compare the restoration gap's open options by artifact AUROC on one set of plans"
DEFAULT_PLANS = 600
TOP_ROWS_PRINTED = 15


def add_arguments(p) -> None:
    add_plan_arguments(p, DEFAULT_PLANS)
    p.add_argument("--t-hats", default="0.5,0.7,0.9")
    p.add_argument("--restore-samplers", default="ddim:8,ddpm",
                   help="comma list of restoring samplers, ddpm or ddim:<steps>")
    p.add_argument("--sample-counts", default="1,3,10", help="MC sample counts (the largest is drawn)")


def run(args) -> int:
    from rgg_ros.research.gap_options import option_grid, parse_restore_specs

    common = load_gap_plans(args)
    planner, plans = common.planner, common.plans
    if args.save_plans:
        save_plans_file(args.save_plans, plans)
    artifact = plans.artifact
    if artifact.all() or not artifact.any():
        raise ValueError(f"selection needs normal and artifact plans; got {int(artifact.sum())} "
                         f"artifacts of {len(artifact)}")
    rows, timing = option_grid(planner, plans.normalized, artifact, gap_config(args),
                               [float(v) for v in args.t_hats.split(",")],
                               parse_restore_specs(args.restore_samplers),
                               [int(v) for v in args.sample_counts.split(",")], common.seeds["gap"], args.n_boot,
                               args.seed, not args.no_progress)
    baselines = _baselines(args, common, not args.no_progress)
    results = header(args, common) | {
        "n_plans": len(artifact), "artifact_rate": float(artifact.mean()), "restore_timing": timing,
        "baselines": baselines, "rows": rows}
    write_json(args.out, results)
    print(f"{planner.config.env}: {len(artifact)} plans, {int(artifact.sum())} artifacts; best options by AUROC:")
    for r in rows[:TOP_ROWS_PRINTED]:
        rho = "" if r["spearman_vs_ddpm"] is None else f"  rho vs ddpm {r['spearman_vs_ddpm']:.2f}"
        steps = "" if r["n_steps"] is None else f":{r['n_steps']}"
        print(f"  {format_auroc(r['auroc'])}  t_hat {r['t_hat']} {r['sampler']}{steps} n={r['n_samples']} "
              f"{r['dims']} {r['distance']} {r['units']} {r['reduction']}{rho}")
    for name, a in baselines.items():
        print(f"  baseline {name:26s} {format_auroc(a)}")
    for t in timing:
        print(f"  restore t_hat {t['t_hat']} {t['sampler']}:{t['n_steps']} x{t['n_samples']}: "
              f"{t['plans_per_s']:.1f} plans/s")
    print(f"wrote {args.out}")
    return 0


def _baselines(args, common, progress) -> dict:
    """realism, rarity and k-NN distance in both feature spaces, with path length for reference."""
    from rgg_ros.evaluation import gap_detection as gd
    from rgg_ros.guidance.sample_quality import FEATURES

    planner, plans = common.planner, common.plans
    out = {}
    for features in FEATURES:
        qcfg = replace(quality_config(args), features=features)
        scores, _ = gd.quality_scores(gd.fit_real_manifold(planner, common.arrays, qcfg, progress),
                                      plans.normalized, planner.config.action_dim)
        aurocs = gd.detection_aurocs({m: scores[m] for m in ("realism", "rarity", "knn_distance")},
                                     plans.artifact, args.n_boot, args.seed)
        out |= {f"{m} ({features})": a for m, a in aurocs.items()}
    return out | gd.detection_aurocs({"path_cells": gd.path_cells(planner.domain.geometry, plans)}, plans.artifact,
                                     args.n_boot, args.seed)
