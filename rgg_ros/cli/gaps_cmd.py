"""Restoration gap: does it detect infeasible (wall-crossing) plans, against realism and rarity?

rgg gaps --bundle maze2d-large --plans N --seed S --out gaps.json [--save-plans plans.npz]
    N Diffuser plans from dataset start/goal pairs (start: a recorded state; goal: a recorded
    expert goal, at rest; rows drawn uniformly with --seed). Per plan: restoration gap, artifact (a
    knot-to-knot transition crosses a wall), realism, rarity, k-NN distance, start-goal path length
    and, unless --no-execute, the score of executing it once in the simulator. AUROC of each metric
    for detecting artifacts with bootstrap 95% intervals, throughput in plans/s, and PNGs beside
    --out: score densities (normal vs artifact), top-K% score curves, example plans.

--from-plans plans.npz reuses plans written by --save-plans instead of drawing new ones.
--plan-chunk C draws, measures and executes the plans in chunks of C, chunk i from the seed and i
alone (chunk 0 from --seed itself: without --plan-chunk the one chunk is every plan); --workers N /
--ray-address run the chunks as Ray tasks, with the same results. The
gap's option selection and Proposition 1 are studies: `rgg research gap-options`, `gap-threshold`.
"""
from __future__ import annotations

import time
from pathlib import Path

from rgg_ros.cli.gap_plans import (add_plan_arguments, gap_config, header, measure_chunked, quality_config,
                                   save_plans_file, write_json)
from rgg_ros.scale.ray_chunks import add_scale_arguments

HELP = "restoration gap: artifact detection (AUROC against realism / rarity, top-K scores)"
DEFAULT_PLANS = 2000


def add_arguments(p) -> None:
    add_plan_arguments(p, DEFAULT_PLANS)
    p.add_argument("--no-execute", action="store_true", help="skip the simulator (no top-K figure)")
    p.add_argument("--plan-chunk", type=int, help="plans per chunk (default: all plans in one chunk)")
    add_scale_arguments(p)


def run(args) -> int:
    return run_detect(args)


def run_detect(args) -> int:

    from rgg_ros.evaluation import gap_detection as gd
    from rgg_ros.evaluation.gap_figures import plot_gap_examples, plot_score_densities, plot_top_k

    from rgg_ros.cli.gap_plans import gap_chunk_context
    from rgg_ros.scale.ray_chunks import ChunkRunner, scale_from_args, worker_spec

    progress = not args.no_progress
    if args.plan_chunk is not None and args.plan_chunk < 1:
        raise ValueError(f"--plan-chunk must be >= 1, got {args.plan_chunk}")
    runner = ChunkRunner(scale_from_args(args), setup=gap_chunk_context, spec=worker_spec(args))
    common, gaps, executed, seconds = measure_chunked(args, runner)
    planner, arrays, plans = common.planner, common.arrays, common.plans
    n = len(gaps)
    cfg, qcfg = gap_config(args), quality_config(args)
    t0 = time.perf_counter()
    manifold = gd.fit_real_manifold(planner, arrays, qcfg, progress)
    fit_s = time.perf_counter() - t0
    quality, quality_rate = gd.quality_scores(manifold, plans.normalized, planner.config.action_dim)
    metrics = {"restoration_gap": gaps, "realism": quality["realism"], "rarity": quality["rarity"],
               "knn_distance": quality["knn_distance"], "path_cells": gd.path_cells(planner.domain.geometry, plans)}
    artifact = plans.artifact
    results = header(args, common) | {"plan_chunk": args.plan_chunk} | {
        "gap_config": cfg.to_dict(), "quality_config": qcfg.to_dict(), "n_plans": len(gaps),
        "artifact_rate": float(artifact.mean()),
        "auroc": gd.detection_aurocs(metrics, artifact, args.n_boot, args.seed),
        "auroc_note": "artifact detection by each metric's badness: gap, rarity, k-NN distance and path "
                      "length as they are, realism negated; 95% intervals from a stratified bootstrap",
        "throughput": {"planning_plans_per_s": None if args.from_plans else n / max(seconds["plan"], 1e-9),
                       "restoration_gap_plans_per_s": n / max(seconds["gap"], 1e-9),
                       "realism_rarity_plans_per_s": quality_rate, "real_manifold_fit_s": fit_s,
                       "execution_plans_per_s": None if executed is None else n / max(seconds["execute"], 1e-9),
                       "note": f"torch threads {args.threads} (per worker); per-stage time summed over chunks; "
                               f"the 2-core machine may be shared"},
        "on_real_manifold_rate": float(quality["on_real_manifold"].mean()),
    }
    if executed is not None:
        results |= gd.execution_summary(executed, artifact, metrics)
        # what a robot cares about: does following the plan touch a wall (many clean plans do)
        results["auroc_wall_contact"] = gd.detection_aurocs(metrics, executed["wall_contact"], args.n_boot, args.seed)
    results["plans"] = [_plan_record(i, plans, metrics, quality, executed) for i in range(len(gaps))]
    out = Path(args.out)
    write_json(out, results)
    title = f"{planner.config.env}: {len(gaps)} plans, {100 * artifact.mean():.1f}% artifacts"
    pngs = [plot_score_densities(metrics, artifact, out.with_name(out.stem + "_densities.png"), title),
            plot_gap_examples(planner.config.env, plans.world, plans.crossings, gaps,
                              out.with_name(out.stem + "_examples.png"))]
    if executed is not None:
        curves = {m: results["top_k"][m] for m in metrics}
        pngs.append(plot_top_k(curves, out.with_name(out.stem + "_top_k.png"), results["top_k_wall_contact"],
                               title))
    if args.save_plans:
        extra = {} if executed is None else {f"executed_{k}": v for k, v in executed.items()}
        save_plans_file(args.save_plans, plans, on_real_manifold=quality["on_real_manifold"], **metrics, **extra)
    _print_detect(results, out, pngs)
    return 0


def _plan_record(i, plans, metrics, quality, executed) -> dict:
    rec = {"index": i, "start": plans.starts[i].round(4).tolist(), "goal": plans.goals[i].round(4).tolist(),
           "artifact": bool(plans.artifact[i]), "wall_crossings": int(plans.crossings[i].sum()),
           "on_real_manifold": bool(quality["on_real_manifold"][i])}
    rec |= {m: float(v[i]) for m, v in metrics.items()}
    if executed is not None:
        rec |= {"score": float(executed["score"][i]), "return": float(executed["return"][i]),
                "wall_contact": bool(executed["wall_contact"][i])}
    return rec


def _print_detect(results: dict, out: Path, pngs) -> None:
    print(f"{results['env']}: {results['n_plans']} plans, artifacts {100 * results['artifact_rate']:.1f}%")
    for m, a in results["auroc"].items():
        if a is not None:
            print(f"  AUROC {m:16s} {a['value']:.3f} [{a['ci95'][0]:.3f}, {a['ci95'][1]:.3f}]")
    t = results["throughput"]
    planning = "n/a" if t["planning_plans_per_s"] is None else f"{t['planning_plans_per_s']:.1f}"
    print(f"  throughput: planning {planning}, restoration gap "
          f"{t['restoration_gap_plans_per_s']:.1f}, realism/rarity {t['realism_rarity_plans_per_s']:.0f} plans/s")
    if "top_k" in results:
        print("  top-10% score: " + ", ".join(f"{m} {results['top_k'][m][0]:.1f}" for m in results["auroc"])
              + f"; all plans {results['execution']['score_mean']:.1f}")
    print(f"wrote {out} and " + ", ".join(str(p) for p in pngs))
