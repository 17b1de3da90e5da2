"""Evaluate a planner in Maze2D with the paper's protocol and write results JSON plus a PNG.

Plan once at the episode start, follow the plan with Diffuser's controller to the time limit.
--strict-walls ends an episode at its first wall contact (what a robot that must not touch walls
needs); the paper's protocol stays the default.
"""
from __future__ import annotations

import json
from pathlib import Path

HELP = "closed-loop evaluation in the simulator (results JSON + PNG)"
PLANNERS = ("diffuser", "rgg", "rgg+", "dg", "realism", "rarity", "knn", "gap-rank", "batch-gap", "expert")
SELECTING = ("rgg", "rgg+", "dg", "realism", "rarity", "knn", "gap-rank", "batch-gap")  # 8 candidates per plan by default


def add_arguments(p) -> None:
    p.add_argument("--env", required=True)
    p.add_argument("--multi-task", action="store_true", help="Multi2D: a random goal per episode")
    p.add_argument("--planner", default="diffuser", choices=PLANNERS)
    p.add_argument("--bundle", help="bundle name or path (default: the shipped bundle for --env)")
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--strict-walls", action="store_true")
    p.add_argument("--sampler", default="ddpm", choices=("ddpm", "ddim"))
    p.add_argument("--n-steps", type=int, help="ddim steps (default: all T)")
    p.add_argument("--batch-size", type=int, default=50)
    p.add_argument("--gap-bundle", help="gap predictor bundle (default: <bundle>-gap)")
    p.add_argument("--n-samples", type=int, help="candidates per plan (default 1 for diffuser, 8 for the others)")
    p.add_argument("--data", help="dataset .npz of the realism / rarity / knn rankings (default data/<env>.npz)")
    p.add_argument("--alpha", type=float, default=0.05)
    p.add_argument("--beta", type=float, default=1.0)
    p.add_argument("--lambda", dest="lam", type=float, help="RGG+ lambda (default 3.0, the paper's)")
    p.add_argument("--attribution", default="gradcam", choices=("gradcam", "saliency", "deeplift"))
    p.add_argument("--tv-mode", default="first_order", choices=("first_order", "exact"))
    p.add_argument("--grad-at", default="noisy", choices=("noisy", "denoised"),
                   help="RGG: read G at the noisy plan (paper) or at the denoiser's x0 estimate (deviation)")
    p.add_argument("--t-stopgrad", type=int, default=2,
                   help="no guidance at diffusion steps below this (Diffuser's 2; e.g. 40: with DDIM-8 only the route-choosing steps 63, 54, 45)")
    p.add_argument("--tv-knots", default="all", choices=("all", "free"),
                   help="TV of the attribution over all knots (paper) or the free (not inpainted) ones")
    p.add_argument("--out", required=True, help="results JSON path (the PNG goes beside it)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--no-progress", action="store_true")


def make_planner(args):
    """The planner of --planner through the one factory nodes use too (``rgg_ros.methods``).

    Diffuser gets no gap predictor unless --gap-bundle names one, so its plans are timed alone.
    """
    from rgg_ros.evaluation.expert_planner import ExpertPlanner
    from rgg_ros.methods import AUTO_GAP_BUNDLE, DEFAULT_LAMBDA, make_planner as build
    from rgg_ros.planner import SamplerConfig

    bundle = args.bundle or args.env
    method = "diffuser" if args.planner == "expert" else args.planner
    gap = args.gap_bundle or (None if method == "diffuser" else AUTO_GAP_BUNDLE)
    lam = DEFAULT_LAMBDA if args.lam is None else args.lam
    if method == "rgg" and args.lam:
        raise ValueError(f"--planner rgg has no attribution term; --lambda {args.lam} means --planner rgg+")
    model = build(bundle, method, SamplerConfig(args.sampler, args.n_steps), gap_bundle=gap, data=args.data,
                  alpha=args.alpha, beta=args.beta, lambda_=lam, attribution=args.attribution,
                  tv_mode=args.tv_mode, tv_knots=args.tv_knots, grad_at=args.grad_at,
                  t_stopgrad=args.t_stopgrad)
    if model.config.env != args.env:
        raise ValueError(f"bundle {bundle} was trained for {model.config.env}, not {args.env}")
    if args.planner == "expert":
        return ExpertPlanner(args.env, model.config.horizon, model.config.stride)
    return model


def run(args) -> int:
    import torch

    from rgg_ros.evaluation.figures import plot_plans
    from rgg_ros.evaluation.maze2d_eval import EvalConfig, evaluate

    torch.set_num_threads(args.threads)
    planner = make_planner(args)
    n_samples = args.n_samples or (8 if args.planner in SELECTING else 1)
    cfg = EvalConfig(env=args.env, episodes=args.episodes, seed=args.seed, multi_task=args.multi_task,
                     strict_walls=args.strict_walls, batch_size=args.batch_size, n_samples=n_samples)
    results = evaluate(planner, cfg, progress=not args.no_progress, keep_paths=8)
    drawn = results.pop("_drawn")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1))
    for d, e in zip(drawn, results["per_episode"]):
        d["label"] = f"ep {e['episode']}: score {e['score']:.0f}" + (" ARTIFACT" if e["artifact"] else "")
    png = plot_plans(args.env, drawn, out.with_suffix(".png"),
                     title=f"{results['planner']} on {args.env}{' Multi2D' if args.multi_task else ''}")
    s = results["score"]
    print(f"{results['planner']} {args.env}{' multi2d' if args.multi_task else ''}"
          f"{' strict-walls' if args.strict_walls else ''}: score {s['mean']:.1f} +- {s['se']:.1f} "
          f"over {results['episodes']} episodes, success {100 * results['success_rate']:.0f}%, "
          f"artifacts {100 * results['artifact_rate']:.1f}% ({100 * results['artifact_rate_inflated']:.1f}% "
          f"with walls inflated by the ball radius), collisions {100 * results['collision_rate']:.1f}%, "
          f"latency p50 {results['latency_ms']['p50']:.1f} ms/plan")
    if results["own_score"]:
        print(f"  own-normalized score {results['own_score']['mean']:.1f} +- {results['own_score']['se']:.1f}")
    print(f"wrote {out} and {png}")
    return 0
