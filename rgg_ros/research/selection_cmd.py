"""RGG's selection step, isolated: which criterion keeps a feasible plan among a task's candidates?

rgg research selection --env maze2d-large --bundle B --tasks 200 --candidates 8 --seed 3000 --out sel.json
    Draws --candidates unguided Diffuser plans for each of --tasks evaluation tasks (the start and
    goal of `rgg eval --seed S` episode i), scores every candidate by the predicted gap (needs a
    gap bundle), the restoration gap, realism, rarity, the k-NN distance and, when a `-dg` bundle
    exists, the discriminator; prints and writes the artifact rate of the candidate each criterion
    keeps, its within-task AUROC and its pooled AUROC, beside the first candidate and the oracle.
    --guided-alpha A also draws the candidates with RGG guidance (alpha A, same noise) and reports
    what the gradient alone does to them: artifact rate, predicted gap, length, flips.
"""
from __future__ import annotations

import json
from pathlib import Path

from rgg_ros.cli.dataset_source import add_dataset_arguments, ensure_dataset
from rgg_ros.planner_factory import load_planner

HELP = "which criterion picks a feasible plan among one task's candidates (RGG's selection)"


def add_arguments(p) -> None:
    p.add_argument("--env", default="maze2d-large")
    p.add_argument("--multi-task", action="store_true")
    p.add_argument("--bundle", help="diffusion bundle (default: the shipped one of --env)")
    p.add_argument("--gap-bundle", help="default <bundle>-gap")
    add_dataset_arguments(p, "realism / rarity")
    p.add_argument("--tasks", type=int, default=200)
    p.add_argument("--candidates", type=int, default=8)
    p.add_argument("--seed", type=int, default=3000)
    p.add_argument("--sampler", default="ddim", choices=("ddpm", "ddim"))
    p.add_argument("--n-steps", type=int, default=8)
    p.add_argument("--no-restoration-gap", action="store_true", help="skip the (slow) true gap")
    p.add_argument("--guided-alpha", type=float, default=0.0,
                   help="> 0: also draw RGG-guided candidates with this alpha (same noise) and compare")
    p.add_argument("--guided-grad-at", default="noisy", choices=("noisy", "denoised"),
                   help="with --guided-alpha: read G at the noisy plan (paper) or at the x0 estimate")
    p.add_argument("--guided-t-stopgrad", type=int, default=2,
                   help="with --guided-alpha: no guidance at diffusion steps below this (Diffuser's 2)")
    p.add_argument("--out", required=True)
    p.add_argument("--threads", type=int, default=1)


def run(args) -> int:
    import numpy as np
    import torch

    from rgg_ros.bundle import BundleError
    from rgg_ros.evaluation.gap_detection import conditions_of
    from rgg_ros.research.selection_study import (arrival_fraction, candidates_for_tasks, path_lengths,
                                                    selection_rates)
    from rgg_ros.guidance.gap_bundle import (DISCRIMINATOR_KIND, default_discriminator_bundle, default_gap_bundle,
                                             load_gap_predictor)
    from rgg_ros.guidance.ranking import BatchGapRanker, fit_real_manifold
    from rgg_ros.guidance.restoration_gap import GapConfig, restoration_gap
    from rgg_ros.guidance.sample_quality import badness, window_features
    from rgg_ros.planner import SamplerConfig
    from sim_bridge.data.dataset_io import load_dataset
    from sim_bridge.envs.maze2d import Maze2DEnv

    torch.set_num_threads(args.threads)
    bundle = args.bundle or args.env
    sampler = SamplerConfig(args.sampler, args.n_steps if args.sampler == "ddim" else None)
    planner = load_planner(bundle, sampler, gap_bundle=args.gap_bundle or default_gap_bundle(str(bundle)))
    if planner.config.env != args.env:
        raise ValueError(f"bundle {bundle} was trained for {planner.config.env}, not {args.env}")
    env = Maze2DEnv(args.env, multi_task=args.multi_task)
    env.close()  # only its goal radius and geometry are read
    tasks = planner.domain.episode_tasks(args.seed, args.tasks, args.multi_task)
    starts, goals = np.array([t.start for t in tasks]), np.array([t.goal for t in tasks])
    x, crossings = candidates_for_tasks(planner, starts, goals, args.candidates, args.seed)
    artifact = crossings.any(axis=-1)
    n, m = artifact.shape
    flat = x.reshape(n * m, *x.shape[2:])
    scores = {"predicted_gap": planner.score_candidates(flat)[0]}
    if not args.no_restoration_gap:
        scores["restoration_gap"] = restoration_gap(planner.diffusion, flat, conditions_of(flat), GapConfig(),
                                                    torch.Generator().manual_seed(args.seed)).numpy()
    # the gap at t_hat = 1 read against the task's other candidates (free: no network call)
    scores["batch_gap"] = BatchGapRanker(action_dim=planner.config.action_dim).badness(flat, m)
    arrays, _ = load_dataset(ensure_dataset(args.env, args.data, args.data_steps))
    manifold = fit_real_manifold(arrays, planner.config.knots, planner.config.stride, planner.normalizer)
    scores |= {k: v for k, v in manifold.scores(window_features(flat[..., planner.config.action_dim:])).items()
               if k in ("realism", "rarity", "knn_distance")}
    try:
        disc, _ = load_gap_predictor(default_discriminator_bundle(str(bundle)), planner, kind=DISCRIMINATOR_KIND)
        with torch.no_grad():
            scores["discriminator"] = disc(flat, torch.zeros(len(flat), dtype=torch.long)).numpy()
    except BundleError:
        pass  # no discriminator trained for this bundle
    criteria = {k: badness(k, v).reshape(n, m) for k, v in scores.items()}
    world = planner.normalizer.unnormalize(x.numpy()).astype(float)
    measures = {"arrival": arrival_fraction(world, np.asarray(goals, dtype=float)[:, None, :2], env.goal_radius),
                "length": path_lengths(world),
                "inflated_artifact": env.geometry.plan_crossings(world, env.geometry.ball_radius).any(-1)}
    result = {"env": args.env, "multi_task": args.multi_task, "bundle_sha256": planner.bundle_id,
              "gap_bundle_sha256": planner.gap_bundle_id, "tasks": n, "candidates": m, "seed": args.seed,
              "sampler": args.sampler, "n_steps": args.n_steps, "criteria": selection_rates(criteria, artifact, measures)}
    if args.guided_alpha > 0:
        unguided = {"artifact": artifact, "predicted_gap": scores["predicted_gap"].reshape(n, m),
                    "length": measures["length"]}
        result["guidance"] = _guidance_effect(args, planner, sampler, starts, goals, unguided)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))
    tasks = result["criteria"]["_tasks"]
    print(f"{args.env}{' multi2d' if args.multi_task else ''}: {n} tasks x {m} candidates; {tasks['mixed']} tasks "
          f"mixed, {tasks['all_artifact']} all artifacts, {tasks['all_clean']} all clean")
    def fmt(v):
        return "n/a" if v is None else f"{v:.3f}"

    for name, r in result["criteria"].items():
        if name.startswith("_"):
            continue
        extra = "" if "within_task_auroc" not in r else (
            f"   within-task AUROC {fmt(r['within_task_auroc'])}   pooled AUROC {fmt(r['pooled_auroc'])}")
        if "kept_arrival" in r:
            extra += (f"   inflated {100 * r['kept_inflated_artifact']:4.1f}%   length {r['kept_length']:5.2f}"
                      f"   at the goal after {100 * r['kept_arrival']:.0f}% of the plan")
        print(f"  {name:16s} keeps {100 * r['artifact_rate']:5.1f}% artifacts{extra}")
    if "guidance" in result:
        _print_guidance(result["guidance"])
    print(f"wrote {out}")
    return 0


def _guidance_effect(args, planner, sampler, starts, goals, unguided: dict) -> dict:
    """RGG-guided candidates from the same seed beside the unguided ones (``guidance_effect``)."""
    from rgg_ros.research.selection_study import candidates_for_tasks, guidance_effect, path_lengths
    from rgg_ros.planner_factory import make_planner
    from rgg_ros.planner_config import GuidanceConfig, PlannerConfig

    guidance = GuidanceConfig(alpha=args.guided_alpha, grad_at=args.guided_grad_at, t_stopgrad=args.guided_t_stopgrad)
    guided = make_planner(args.bundle or args.env, PlannerConfig(method="rgg", sampler=sampler, guidance=guidance),
                          gap_bundle=args.gap_bundle or "auto")
    n, m = unguided["artifact"].shape
    x, crossings = candidates_for_tasks(guided, starts, goals, m, args.seed, guide=guided.guide)
    world = planner.normalizer.unnormalize(x.numpy()).astype(float)
    side = {"artifact": crossings.any(axis=-1), "length": path_lengths(world),
            "predicted_gap": planner.score_candidates(x.reshape(n * m, *x.shape[2:]))[0].reshape(n, m)}
    return {"alpha": args.guided_alpha, "grad_at": args.guided_grad_at, "t_stopgrad": args.guided_t_stopgrad} | \
        guidance_effect(unguided, side)


def _print_guidance(g: dict) -> None:
    print(f"  RGG guidance, alpha {g['alpha']:g}, same noise:")
    for name in ("unguided", "guided"):
        r = g[name]
        print(f"    {name:9s} candidates {100 * r['candidate_artifact_rate']:5.1f}% artifacts, predicted gap "
              f"{r['mean_predicted_gap']:.3f}, length {r['mean_length']:.2f}; lowest predicted gap keeps "
              f"{100 * r['kept_artifact_rate']:5.1f}% artifacts")
    f = g["flips"]
    print(f"    guidance turned {100 * f['clean_to_artifact']:.1f}% of candidates from clean into crossing, "
          f"{100 * f['artifact_to_clean']:.1f}% from crossing into clean")
