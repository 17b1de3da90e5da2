"""Restoration gap: artifact detection against realism and rarity, option selection, Proposition 1.

rgg gaps --bundle maze2d-large --plans N --seed S --out gaps.json [--save-plans plans.npz]
    N Diffuser plans from dataset start/goal pairs (start: a recorded state; goal: a recorded expert
    goal, at rest; rows drawn uniformly with --seed). Per plan: restoration gap, artifact (a
    knot-to-knot transition crosses a wall), realism, rarity, k-NN distance, start-goal path length
    and, unless --no-execute, the score of executing it once in the simulator. AUROC of each metric
    for detecting artifacts with bootstrap 95% intervals, throughput in plans/s, and PNGs beside
    --out: score densities (normal vs artifact), top-K% score curves, example plans.
rgg gaps select --bundle ... --plans N --seed S --out select.json
    Every combination of the gap's open options (t_hat, MC samples, restoring sampler, dims,
    distance, units, reduction) by AUROC on one set of seeds; Spearman's rho of each fast restore
    against the full DDPM restore of the same options; realism/rarity baselines in both feature spaces.
rgg gaps threshold --bundle ... --plans N --seed S --out threshold.json
    Proposition 1: C = max (or --quantile) of the score norm over half of the normal plans, the
    threshold b, min Delta, and the empirical type I / II errors of the test gap > b on the rest.
    Uses the paper's gap (mean L2 over the whole plan, normalized units).

Every action can reuse plans written by --save-plans (--from-plans plans.npz) instead of drawing
new ones. Options may come before or after the action word.
"""
from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

HELP = "restoration gap: artifact detection (AUROC, top-K), option selection, Proposition 1"
DEFAULT_PLANS = {None: 2000, "select": 600, "threshold": 1000}  # per action


# ------------------------------------------------------------------------------ arguments
def _plan_arguments(p, with_defaults: bool = True) -> None:
    """Options of every action. The action parsers get them without defaults, so an option given
    before the action word (``rgg gaps --plans 9 select``) is not overwritten by a default."""
    import argparse

    from rgg_ros.guidance.restoration_gap import DIMS, DISTANCES, REDUCTIONS, SAMPLERS, UNITS, GapConfig
    from rgg_ros.guidance.sample_quality import FEATURES, QualityConfig

    gap, quality = GapConfig(), QualityConfig()

    def opt(*names, default=None, **kw):
        p.add_argument(*names, default=default if with_defaults else argparse.SUPPRESS, **kw)

    opt("--bundle", default="maze2d-large", help="Diffuser bundle name or path")
    opt("--data", help="dataset .npz for start/goal pairs and real windows (default data/<env>.npz)")
    opt("--plans", type=int, help="plans to draw (default 2000; select 600; threshold 1000)")
    opt("--seed", type=int, default=0, help="start/goal pairs, plan samples and gap noise")
    opt("--plan-sampler", default="ddpm", choices=SAMPLERS, help="how the plans are drawn")
    opt("--plan-steps", type=int, help="ddim steps of the plan sampler (default all T)")
    opt("--t-hat", type=float, default=gap.t_hat)
    opt("--n-samples", type=int, default=gap.n_samples)
    opt("--restore-sampler", default=gap.sampler, choices=SAMPLERS)
    opt("--restore-steps", type=int, default=gap.n_steps, help="ddim restore steps (ddpm: all)")
    opt("--reduction", default=gap.reduction, choices=REDUCTIONS)
    opt("--dims", default=gap.dims, choices=DIMS)
    opt("--distance", default=gap.distance, choices=DISTANCES)
    opt("--units", default=gap.units, choices=UNITS)
    opt("--chunk-size", type=int, default=gap.chunk_size, help="plans x samples per denoise call")
    opt("--k", type=int, default=quality.k, help="k-NN of realism / rarity")
    opt("--n-real", type=int, default=quality.n_real, help="real windows for realism / rarity")
    opt("--features", default=quality.features, choices=FEATURES, help="realism / rarity features")
    opt("--n-boot", type=int, default=1000, help="bootstrap resamples of each AUROC")
    opt("--from-plans", help="plans .npz written by --save-plans instead of drawing new ones")
    opt("--save-plans", help="write the plans (normalized and world), labels and scores (.npz)")
    opt("--out", help="results JSON (PNGs go beside it)")
    opt("--threads", type=int, default=1)
    opt("--no-progress", action="store_true", default=False)


def add_arguments(p) -> None:
    _plan_arguments(p)
    p.add_argument("--no-execute", action="store_true", help="skip the simulator (no top-K figure)")
    sub = p.add_subparsers(dest="action", metavar="{select,threshold}", help="(optional) what else to do")
    sel = sub.add_parser("select", help="compare the gap's options by AUROC on one set of seeds")
    _plan_arguments(sel, with_defaults=False)
    sel.add_argument("--t-hats", default="0.5,0.7,0.9")
    sel.add_argument("--restore-samplers", default="ddim:8,ddpm",
                     help="comma list of restoring samplers, ddpm or ddim:<steps>")
    sel.add_argument("--sample-counts", default="1,3,10", help="MC sample counts (the largest is drawn)")
    th = sub.add_parser("threshold", help="Proposition 1: C, b, and the empirical errors of gap > b")
    _plan_arguments(th, with_defaults=False)
    th.add_argument("--delta", type=float, default=0.05, help="each error is bounded by 2 delta")
    th.add_argument("--quantile", type=float, default=1.0, help="C as this quantile of the score norms (1 = max)")
    th.add_argument("--score-at", default="clean", choices=("clean", "perturbed"))
    th.add_argument("--calibration-fraction", type=float, default=0.5, help="normal plans used for C")


def gap_config(args, **overrides):
    from rgg_ros.guidance.restoration_gap import GapConfig

    cfg = GapConfig(t_hat=args.t_hat, n_samples=args.n_samples, sampler=args.restore_sampler,
                    n_steps=args.restore_steps if args.restore_sampler == "ddim" else None,
                    reduction=args.reduction, dims=args.dims, distance=args.distance, units=args.units,
                    chunk_size=args.chunk_size)
    return replace(cfg, **overrides)


def quality_config(args):
    from rgg_ros.guidance.sample_quality import QualityConfig

    return QualityConfig(k=args.k, n_real=args.n_real, features=args.features)


def _seeds(seed: int) -> dict[str, int]:
    """Independent streams for pairs, plan samples and gap noise, all derived from --seed."""
    import numpy as np

    children = np.random.SeedSequence(seed).spawn(3)
    return {name: int(c.generate_state(1)[0]) for name, c in zip(("pairs", "plans", "gap"), children)}


def _common(args):
    """Planner, dataset and plans shared by every action."""
    import numpy as np

    from rgg_ros.evaluation.gap_detection import dataset_start_goal_pairs, generate_plans, load_plans
    from rgg_ros.planner import Planner, SamplerConfig
    from sim_bridge.data.dataset_io import load_dataset

    if not args.out:
        raise ValueError("--out is required")
    planner = Planner.from_bundle(args.bundle, SamplerConfig(args.plan_sampler, args.plan_steps))
    data = Path(args.data or f"data/{planner.config.env}.npz")
    arrays, _ = load_dataset(data)
    seeds = _seeds(args.seed)
    if args.from_plans:
        plans = load_plans(args.from_plans)
        if plans.normalized.shape[1] != planner.config.knots:
            raise ValueError(f"{args.from_plans}: plans of {plans.normalized.shape[1]} knots, "
                             f"{args.bundle} plans {planner.config.knots}")
    else:
        starts, goals = dataset_start_goal_pairs(arrays, planner.geometry, args.plans,
                                                 np.random.default_rng(seeds["pairs"]))
        plans = generate_plans(planner, starts, goals, seeds["plans"], progress=not args.no_progress)
    if args.save_plans and args.action is not None:  # detect saves its plans with their scores
        _save(args.save_plans, plans)
    return planner, arrays, seeds, plans, data


def _save(path, plans, **extra) -> None:
    from rgg_ros.evaluation.gap_detection import save_plans

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_plans(path, plans, **extra)


def _write_json(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=1))


def _header(args, planner, data, seeds) -> dict:
    return {"bundle": str(args.bundle), "bundle_sha256": planner.bundle_id, "env": planner.config.env,
            "knots": planner.config.knots, "stride": planner.config.stride, "data": str(data),
            "seed": args.seed, "derived_seeds": seeds, "from_plans": args.from_plans,
            "plan_sampler": {"sampler": args.plan_sampler, "n_steps": args.plan_steps}}


# ------------------------------------------------------------------------------ detect
def run_detect(args) -> int:

    from rgg_ros.evaluation import gap_detection as gd
    from rgg_ros.evaluation.gap_figures import plot_gap_examples, plot_score_densities, plot_top_k

    progress = not args.no_progress
    planner, arrays, seeds, plans, data = _common(args)
    cfg, qcfg = gap_config(args), quality_config(args)
    gaps, gap_rate = gd.compute_gaps(planner, plans.normalized, cfg, seeds["gap"], progress)
    t0 = time.perf_counter()
    manifold = gd.fit_real_manifold(planner, arrays, qcfg, progress)
    fit_s = time.perf_counter() - t0
    quality, quality_rate = gd.quality_scores(manifold, plans.normalized, planner.config.action_dim)
    metrics = {"restoration_gap": gaps, "realism": quality["realism"], "rarity": quality["rarity"],
               "knn_distance": quality["knn_distance"], "path_cells": gd.path_cells(planner.geometry, plans)}
    artifact = plans.artifact
    t0 = time.perf_counter()
    executed = None if args.no_execute else gd.execute_plans(planner.config.env, plans, planner.config.stride,
                                                             progress)
    execute_rate = None if executed is None else len(gaps) / (time.perf_counter() - t0)
    results = _header(args, planner, data, seeds) | {
        "gap_config": cfg.to_dict(), "quality_config": qcfg.to_dict(), "n_plans": len(gaps),
        "artifact_rate": float(artifact.mean()),
        "auroc": gd.detection_aurocs(metrics, artifact, args.n_boot, args.seed),
        "auroc_note": "artifact detection by each metric's badness: gap, rarity, k-NN distance and path "
                      "length as they are, realism negated; 95% intervals from a stratified bootstrap",
        "throughput": {"planning_plans_per_s": plans.plans_per_s, "restoration_gap_plans_per_s": gap_rate,
                       "realism_rarity_plans_per_s": quality_rate, "real_manifold_fit_s": fit_s,
                       "execution_plans_per_s": execute_rate,
                       "note": f"torch threads {args.threads}; the 2-core machine may be shared"},
        "on_real_manifold_rate": float(quality["on_real_manifold"].mean()),
    }
    if executed is not None:
        results |= gd.execution_summary(executed, artifact, metrics)
        # what a robot cares about: does following the plan touch a wall (many clean plans do)
        results["auroc_wall_contact"] = gd.detection_aurocs(metrics, executed["wall_contact"], args.n_boot, args.seed)
    results["plans"] = [_plan_record(i, plans, metrics, quality, executed) for i in range(len(gaps))]
    out = Path(args.out)
    _write_json(out, results)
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
        _save(args.save_plans, plans, on_real_manifold=quality["on_real_manifold"], **metrics, **extra)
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


# ------------------------------------------------------------------------------ select
def run_select(args) -> int:
    from rgg_ros.evaluation.gap_options import option_grid, parse_restore_specs

    planner, arrays, seeds, plans, data = _common(args)
    artifact = plans.artifact
    if artifact.all() or not artifact.any():
        raise ValueError(f"selection needs normal and artifact plans; got {int(artifact.sum())} "
                         f"artifacts of {len(artifact)}")
    rows, timing = option_grid(planner, plans.normalized, artifact, gap_config(args), _floats(args.t_hats),
                               parse_restore_specs(args.restore_samplers),
                               [int(v) for v in args.sample_counts.split(",")], seeds["gap"], args.n_boot,
                               args.seed, not args.no_progress)
    baselines = _select_baselines(args, planner, arrays, plans, not args.no_progress)
    results = _header(args, planner, data, seeds) | {
        "n_plans": len(artifact), "artifact_rate": float(artifact.mean()), "restore_timing": timing,
        "baselines": baselines, "rows": rows}
    _write_json(Path(args.out), results)
    print(f"{planner.config.env}: {len(artifact)} plans, {int(artifact.sum())} artifacts; best options by AUROC:")
    for r in rows[:15]:
        rho = "" if r["spearman_vs_ddpm"] is None else f"  rho vs ddpm {r['spearman_vs_ddpm']:.2f}"
        steps = "" if r["n_steps"] is None else f":{r['n_steps']}"
        print(f"  {_fmt_auroc(r['auroc'])}  t_hat {r['t_hat']} {r['sampler']}{steps} n={r['n_samples']} "
              f"{r['dims']} {r['distance']} {r['units']} {r['reduction']}{rho}")
    for name, a in baselines.items():
        print(f"  baseline {name:26s} {_fmt_auroc(a)}")
    for t in timing:
        print(f"  restore t_hat {t['t_hat']} {t['sampler']}:{t['n_steps']} x{t['n_samples']}: "
              f"{t['plans_per_s']:.1f} plans/s")
    print(f"wrote {args.out}")
    return 0


def _floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def _fmt_auroc(a: dict) -> str:
    return f"{a['value']:.3f} [{a['ci95'][0]:.3f}, {a['ci95'][1]:.3f}]"


def _select_baselines(args, planner, arrays, plans, progress) -> dict:
    """realism, rarity and k-NN distance in both feature spaces, with path length for reference."""
    from rgg_ros.evaluation import gap_detection as gd
    from rgg_ros.guidance.sample_quality import FEATURES

    out = {}
    for features in FEATURES:
        qcfg = replace(quality_config(args), features=features)
        scores, _ = gd.quality_scores(gd.fit_real_manifold(planner, arrays, qcfg, progress), plans.normalized,
                                      planner.config.action_dim)
        aurocs = gd.detection_aurocs({m: scores[m] for m in ("realism", "rarity", "knn_distance")},
                                     plans.artifact, args.n_boot, args.seed)
        out |= {f"{m} ({features})": a for m, a in aurocs.items()}
    return out | gd.detection_aurocs({"path_cells": gd.path_cells(planner.geometry, plans)}, plans.artifact,
                                     args.n_boot, args.seed)


# ------------------------------------------------------------------------------ threshold
def run_threshold(args) -> int:
    from rgg_ros.evaluation.gap_threshold import ThresholdConfig, proposition1_study

    planner, _, seeds, plans, data = _common(args)
    cfg = ThresholdConfig(args.delta, args.quantile, args.score_at, args.calibration_fraction)
    study = proposition1_study(planner, plans.normalized, plans.artifact, gap_config(args), cfg,
                               seeds["pairs"], seeds["gap"], not args.no_progress)
    _write_json(Path(args.out), _header(args, planner, data, seeds) | study)
    e, ee = study["errors_at_b"], study["errors_at_b_empirical"]
    c_of = "max" if cfg.quantile == 1 else f"q{cfg.quantile}"
    print(f"Proposition 1 on {planner.config.env} (d = {study['d']}, t_hat step {study['t_hat_step']}, "
          f"sigma_t_hat = {study['sigma_t_hat']:.3f}, delta = {cfg.delta}):")
    print(f"  C = {study['C']:.4f} ({c_of} of ||s_theta|| at the {cfg.score_at} plan over "
          f"{study['n_calibration']} normal plans) -> b = {study['b']:.3f}, min Delta = {study['min_Delta']:.3f}")
    print(f"  test gap > b on {e['n_normal']} held-out normal and {e['n_artifact']} artifact plans: "
          f"type I {e['type_I']}, type II {e['type_II']}")
    print(f"  gap medians {study['gap_median']}; empirical b {study['b_empirical']:.3f}: "
          f"type I {ee['type_I']}, type II {ee['type_II']}")
    print(f"wrote {args.out}")
    return 0


def run(args) -> int:
    import torch

    torch.set_num_threads(args.threads)
    if args.plans is None:
        args.plans = DEFAULT_PLANS[args.action]
    return {"select": run_select, "threshold": run_threshold}.get(args.action, run_detect)(args)
