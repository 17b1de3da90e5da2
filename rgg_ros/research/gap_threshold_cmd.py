"""Does Proposition 1's threshold separate normal from wall-crossing plans?

rgg research gap-threshold --bundle maze2d-large --plans N --seed S --out threshold.json
    C = max (or --quantile) of the score norm over half of the normal plans, the threshold b,
    min Delta, and the empirical type I / II errors of the test gap > b on the rest; beside them
    an empirical b (a quantile of the calibration plans' gaps). Uses the gap of the options given
    (the paper's: --dims all --distance whole --units normalized).
"""
from __future__ import annotations

from rgg_ros.cli.gap_plans import add_plan_arguments, gap_config, header, load_gap_plans, save_plans_file, write_json

HELP = "Proposition 1: C, b, and the empirical errors of the test gap > b"
DEFAULT_PLANS = 1000


def add_arguments(p) -> None:
    add_plan_arguments(p, DEFAULT_PLANS)
    p.add_argument("--delta", type=float, default=0.05, help="each error is bounded by 2 delta")
    p.add_argument("--quantile", type=float, default=1.0, help="C as this quantile of the score norms (1 = max)")
    p.add_argument("--score-at", default="clean", choices=("clean", "perturbed"))
    p.add_argument("--calibration-fraction", type=float, default=0.5, help="normal plans used for C")


def run(args) -> int:
    from rgg_ros.research.gap_threshold import ThresholdConfig, proposition1_study

    common = load_gap_plans(args)
    planner, plans, seeds = common.planner, common.plans, common.seeds
    if args.save_plans:
        save_plans_file(args.save_plans, plans)
    cfg = ThresholdConfig(args.delta, args.quantile, args.score_at, args.calibration_fraction)
    study = proposition1_study(planner, plans.normalized, plans.artifact, gap_config(args), cfg,
                               seeds["pairs"], seeds["gap"], not args.no_progress)
    write_json(args.out, header(args, common) | study)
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
