"""``rgg research sweep``: the paper's planning-budget figure, RGG+ score against the number of
candidate plans, one line per lambda (lambda 0 is RGG). Every point is a full ``rgg eval`` on the same episode seeds,
beside unguided Diffuser with one plan (``--no-baseline`` skips it). A point whose JSON already
sits in --out with the same settings is read back, not rerun: a killed sweep resumes, and adding
a lambda or a budget reruns only the new points.
"""
from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

HELP = "lambda x planning-budget sweep of RGG+ (results JSON per point + figure)"


def add_arguments(p) -> None:
    from rgg_ros.planner_config import ATTRIBUTIONS, SAMPLERS, TV_KNOTS, GuidanceConfig, SamplerConfig

    defaults, sampler = GuidanceConfig(), SamplerConfig()
    p.add_argument("--env", default="maze2d-large")
    p.add_argument("--bundle", help="diffusion bundle (default: the shipped one of --env)")
    p.add_argument("--gap-bundle", help="default: <bundle>-gap")
    p.add_argument("--lambdas", default="0,0.5,1,3,5")
    p.add_argument("--budgets", default="1,4,8", help="candidate plans per episode")
    p.add_argument("--alpha", type=float, default=defaults.alpha)
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=2000)
    p.add_argument("--multi-task", action="store_true")
    p.add_argument("--strict-walls", action="store_true")
    p.add_argument("--sampler", default=sampler.sampler, choices=SAMPLERS)
    p.add_argument("--n-steps", type=int, default=sampler.n_steps)
    p.add_argument("--attribution", default=defaults.attribution, choices=ATTRIBUTIONS)
    p.add_argument("--tv-knots", default=defaults.tv_knots, choices=TV_KNOTS)
    p.add_argument("--no-baseline", action="store_true", help="skip unguided Diffuser (1 plan)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--threads", type=int, default=1)


def run(args) -> int:
    import torch

    from rgg_ros.evaluation.episodes import EvalConfig, evaluate
    from rgg_ros.research.sweep_figure import plot_sweep
    from rgg_ros.planner_factory import make_planner
    from rgg_ros.planner_config import GuidanceConfig, PlannerConfig, SamplerConfig

    torch.set_num_threads(args.threads)
    bundle = args.bundle or args.env
    sampler = SamplerConfig(args.sampler, args.n_steps if args.sampler == "ddim" else None)
    gap_bundle = args.gap_bundle or "auto"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    points = []

    def point(planner, budget: int, name: str) -> dict:
        cfg = EvalConfig(env=args.env, episodes=args.episodes, seed=args.seed, multi_task=args.multi_task,
                         strict_walls=args.strict_walls, n_samples=budget)
        path = out / f"{name}.json"
        if path.is_file():
            res = json.loads(path.read_text())
            if res.get("config") == asdict(cfg) and res.get("guidance") == (
                    asdict(planner.guidance) if planner.guide is not None else None):
                return res
        res = evaluate(planner, cfg, progress=True)
        path.write_text(json.dumps(res, indent=1))
        return res

    baseline = None
    if not args.no_baseline:
        res = point(make_planner(bundle, PlannerConfig(method="diffuser", sampler=sampler), gap_bundle=None), 1, "diffuser-budget1")
        baseline = {"score": res["score"], "artifact_rate": res["artifact_rate"],
                    "collision_rate": res["collision_rate"], "latency_ms": res["latency_ms"]["p50"]}
    # lambda 0 is RGG; every planner loads the bundle itself (small), so they share no state
    def guided(lam: float):
        guidance = GuidanceConfig(alpha=args.alpha, lambda_=lam, attribution=args.attribution, tv_knots=args.tv_knots)
        return make_planner(bundle, PlannerConfig(method="rgg+" if lam > 0 else "rgg", sampler=sampler,
                                                  guidance=guidance), gap_bundle=gap_bundle)

    planners = {lam: guided(lam)
                for lam in (float(v) for v in args.lambdas.split(","))}
    for lam, planner in planners.items():
        for budget in (int(v) for v in args.budgets.split(",")):
            res = point(planner, budget, f"lambda{lam:g}-budget{budget}")
            points.append({"lambda": lam, "budget": budget, "score": res["score"],
                           "artifact_rate": res["artifact_rate"], "collision_rate": res["collision_rate"],
                           "latency_ms": res["latency_ms"]["p50"]})
            print(f"lambda {lam:g} budget {budget}: score {res['score']['mean']:.1f} +- {res['score']['se']:.1f}, "
                  f"artifacts {100 * res['artifact_rate']:.1f}%, collisions {100 * res['collision_rate']:.1f}%")
    any_planner = next(iter(planners.values()))
    summary = {"env": args.env, "bundle": any_planner.bundle_id, "gap_bundle": any_planner.gap_bundle_id,
               "episodes": args.episodes, "seed": args.seed, "multi_task": args.multi_task,
               "strict_walls": args.strict_walls, "sampler": args.sampler, "n_steps": args.n_steps,
               "alpha": args.alpha, "attribution": args.attribution, "tv_knots": args.tv_knots,
               "baseline": baseline, "points": points}
    (out / "sweep.json").write_text(json.dumps(summary, indent=1))
    png = plot_sweep(summary, out / "sweep.png")
    print(f"wrote {out / 'sweep.json'} and {png}")
    return 0
