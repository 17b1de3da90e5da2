"""Benchmarks that print figures and ratios against a baseline measured in the same run.

``rgg bench plan --env maze2d-large``: latency of one plan (median of several runs) at batch 1
and 8, for the shipped configuration and the paper's, with the ratio to the paper's DDPM.
"""
from __future__ import annotations

HELP = "benchmarks (plan latency, ...)"


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="what", required=True)
    pl = sub.add_parser("plan", help="plan latency: shipped vs the paper's configuration")
    pl.add_argument("--env", default="maze2d-large")
    pl.add_argument("--bundle", help="default: the shipped bundle of --env")
    pl.add_argument("--repeats", type=int, default=5)
    pl.add_argument("--fast-steps", type=int, default=8, help="steps of the fast (DDIM) sampler")
    pl.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    pl.add_argument("--no-paper", action="store_true", help="skip the paper's (slow) configuration")


def run(args) -> int:
    import torch

    from rgg_ros.bench.plan_bench import bench_plan
    from rgg_ros.planner import Planner

    if args.threads:
        torch.set_num_threads(args.threads)
    shipped = Planner.from_bundle(args.bundle or args.env)
    c = shipped.config
    print(f"{args.env}: shipped H={c.horizon} stride={c.stride} ({c.knots} knots) T={c.diffusion.n_timesteps} "
          f"dim_mults={tuple(c.unet.dim_mults)}; paper H={c.horizon} stride=1 dim_mults=(1, 4, 8); "
          f"torch threads {torch.get_num_threads()}")
    rows = bench_plan(shipped, repeats=args.repeats, fast_steps=args.fast_steps, include_paper=not args.no_paper)
    base = next((r for r in rows if r.name.startswith("paper") and r.sampler.startswith("ddpm")), None)
    print(f"{'configuration':24s} {'sampler':10s} {'batch 1 ms':>11s} {'batch 8 ms':>11s} {'x faster than paper (b1, b8)':>30s}")
    for r in rows:
        ratio = "" if base is None else f"{base.latency_ms[1] / r.latency_ms[1]:8.1f} {base.latency_ms[8] / r.latency_ms[8]:8.1f}"
        print(f"{r.name:24s} {r.sampler:10s} {r.latency_ms[1]:11.1f} {r.latency_ms[8]:11.1f} {ratio:>30s}")
    return 0
