"""Benchmarks that print figures and ratios against a baseline measured in the same run.

``rgg bench plan --env maze2d-large``: latency of one plan (median of several runs) at batch 1
and 8, for the shipped configuration and the paper's, with the ratio to the paper's DDPM.

``rgg bench node --env maze2d-large``: a planner_node in its own process; GetPlan round trip and
goal_pose -> plan latency (median, p95), beside the planner's own latency for the same plans, so
the ROS overhead is visible.

``rgg bench fuzz``: seeded bad-but-legal inputs against planner_node and sim_bridge_node in their
own processes (cases, answered, crashes, silent wrong plans, RSS); exits 1 on any failure.

``rgg bench soak``: one planner_node in its own process serves 2,000 consecutive valid plans (Maze2D:
GetPlan or goal_pose; closed loop: labelled states on ``observation``) with its RSS sampled: plans
answered, failures, RSS growth after the warm-up against a bound (PASS / FAIL), p50 / p99 latency;
exits 1 on any failure.

``rgg bench conv``: fast inference's convolution kernels against PyTorch's default, per shape.

``rgg bench scale``: labels / hour and eval episodes / hour serially, on 1 and on 2 Ray workers
in one run, with the speed-up and what start-up and serialization cost (rgg_ros/bench/scale_bench.py).

``--device`` (plan, scale, node, fuzz, soak): where the planners run (default cpu; node and fuzz pass it
to planner_node as its ``device`` parameter). Compare latencies of one device only.
"""
from __future__ import annotations

HELP = "benchmarks (plan latency, ...)"


def add_arguments(p) -> None:
    from rgg_ros.cli.planner_args import add_memory_argument, add_preset_argument
    from rgg_ros.device import add_device_argument

    sub = p.add_subparsers(dest="what", required=True)
    pl = sub.add_parser("plan", help="plan latency: shipped vs the paper's configuration")
    pl.add_argument("--env", default="maze2d-large")
    pl.add_argument("--bundle", help="default: the shipped bundle of --env")
    pl.add_argument("--repeats", type=int, default=5)
    pl.add_argument("--fast-steps", type=int, default=8, help="steps of the fast (DDIM) sampler")
    pl.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    pl.add_argument("--no-paper", action="store_true", help="skip the paper's (slow) configuration")
    add_device_argument(pl)
    cv = sub.add_parser("conv", help="fast inference's convolution kernels against the standard one, per shape")
    cv.add_argument("--repeats", type=int, default=200)
    cv.add_argument("--threads", type=int, default=1, help="torch threads (0: torch's default)")
    nd = sub.add_parser("node", help="ROS overhead: get_plan and goal_pose -> plan vs the planner's own latency")
    nd.add_argument("--env", default="maze2d-large")
    nd.add_argument("--bundle", help="default: the shipped bundle of --env")
    nd.add_argument("--method", help="default: PlannerConfig's (gap-rank)")
    nd.add_argument("--sampler", default="ddim", choices=("ddpm", "ddim"))
    nd.add_argument("--n-steps", type=int, default=8, help="ddim steps (0: all)")
    nd.add_argument("--n-samples", type=int, default=None, help="candidates per plan (default: the method's)")
    add_preset_argument(nd)
    nd.add_argument("--repeats", type=int, default=20)
    nd.add_argument("--warmup", type=int, default=3)
    nd.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the benchmark's own)")
    nd.add_argument("--out", default="out/bench-node", help="folder for the node's log")
    add_memory_argument(nd)
    add_device_argument(nd)
    sc = sub.add_parser("scale", help="labels and eval episodes per hour: serial, 1 and 2 Ray workers")
    sc.add_argument("--bundle", default="maze2d-large")
    sc.add_argument("--env", default="maze2d-large")
    sc.add_argument("--data", help="dataset for the labels' start/goal pairs (default data/<env>.npz)")
    sc.add_argument("--plans", type=int, default=256)
    sc.add_argument("--chunk-size", type=int, default=16)
    sc.add_argument("--episodes", type=int, default=256)
    sc.add_argument("--batch-size", type=int, default=16, help="episodes per eval chunk")
    sc.add_argument("--planner", default="diffuser", help="eval method (default diffuser)")
    sc.add_argument("--out", default="results/scale", help="folder for bench-scale.txt")
    add_device_argument(sc)
    fz = sub.add_parser("fuzz", help="seeded bad-but-legal inputs against planner_node and sim_bridge_node")
    fz.add_argument("--env", help="the task the nodes serve (maze2d-*, kuka-stacking, kuka-stacking-conditional, "
                                  "hopper-medium, ...; default: the bundle's)")
    fz.add_argument("--bundle", help="shipped bundle name or bundle folder (default: the shipped model of --env, "
                                     "else maze2d-large)")
    fz.add_argument("--method", help="default: PlannerConfig's (gap-rank) for Maze2D, the domain's otherwise")
    fz.add_argument("--sampler", choices=("ddpm", "ddim"), help="default: ddim for Maze2D, the domain's otherwise")
    fz.add_argument("--n-steps", type=int, help="ddim steps (0: all; default: 8 for Maze2D, the domain's otherwise)")
    fz.add_argument("--cases", type=int, default=400)
    fz.add_argument("--seed", type=int, default=0)
    fz.add_argument("--max-seconds", type=float, default=1800.0, help="no case is sent after this long")
    fz.add_argument("--no-simulator", action="store_true", help="planner_node only")
    fz.add_argument("--rss-bound-mb", type=float, default=None, help="allowed RSS growth per node (default: the fuzz's)")
    fz.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the fuzz's own)")
    fz.add_argument("--out", default="out/bench-fuzz", help="folder for the nodes' logs and fuzz.json")
    add_device_argument(fz)
    sk = sub.add_parser("soak", help="consecutive valid plans from one planner_node: failures, RSS growth, latency")
    sk.add_argument("--env", default="maze2d-large", help="the task served (maze2d-*, hopper-medium, kuka-stacking, ...)")
    sk.add_argument("--bundle", help="shipped bundle name or bundle folder (default: the shipped model of --env)")
    sk.add_argument("--method", help="default: PlannerConfig's (gap-rank) for Maze2D, the domain's otherwise")
    sk.add_argument("--sampler", choices=("ddpm", "ddim"), help="default: ddim for Maze2D, the domain's otherwise")
    sk.add_argument("--n-steps", type=int, help="ddim steps (0: all; default: 8 for Maze2D, the domain's otherwise)")
    sk.add_argument("--plans", type=int, default=2000)
    sk.add_argument("--warmup", type=int, default=100, help="plans before the first RSS sample (no latencies)")
    sk.add_argument("--rss-every", type=int, default=100, help="plans between RSS samples")
    sk.add_argument("--request", choices=("get_plan", "goal_pose"), default="get_plan",
                    help="how Maze2D plans are asked for (closed-loop tasks: labelled states on observation)")
    sk.add_argument("--seed", type=int, default=0, help="of the start / goal pairs or start states")
    sk.add_argument("--rss-bound-mb", type=float, default=None, help="allowed RSS growth after the warm-up (default 50)")
    sk.add_argument("--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the soak's own)")
    sk.add_argument("--out", default="out/bench-soak", help="folder for the node's log")
    sk.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_device_argument(sk)


def run(args) -> int:
    return {"node": run_node, "fuzz": run_fuzz_cmd, "soak": run_soak_cmd, "scale": run_scale, "conv": run_conv}.get(args.what, run_plan)(args)


def run_conv(args) -> int:
    import torch

    from rgg_ros.bench.control_step_bench import machine_description
    from rgg_ros.bench.conv_kernel_bench import KERNEL, bench_conv_kernels, format_rows

    if args.threads:
        torch.set_num_threads(args.threads)
    print(f"1-D convolutions, kernel {KERNEL}, median us: without gradient (left) the standard kernel and the "
          f"batch-as-image layout; forward + backward to the input (right) the standard kernel and im2col; x: the "
          f"other kernel / standard; picked: what fast inference runs")
    print(f"machine: {machine_description()}")
    print(format_rows(bench_conv_kernels(repeats=args.repeats)))
    return 0


def run_scale(args) -> int:
    import shlex
    import sys
    from pathlib import Path

    from rgg_ros.bench.scale_bench import bench_scale, format_table
    from rgg_ros.device import device_from_args

    device_from_args(args)   # refused here if it is not there
    command = "rgg " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[0].endswith("rgg") else "rgg bench scale"
    print(f"{args.env}: label {args.plans} plans in chunks of {args.chunk_size}, eval {args.episodes} episodes of "
          f"{args.planner} in batches of {args.batch_size}: in this process, then on 1 and 2 Ray workers", flush=True)
    table = format_table(bench_scale(args.bundle, args.env, args.data, args.plans, args.chunk_size, args.episodes,
                                     args.batch_size, args.planner, say=lambda t: print(t, flush=True),
                                     device=args.device), command)
    print(table)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench-scale.txt").write_text(table + "\n")
    print(f"wrote {out / 'bench-scale.txt'}")
    return 0


def run_fuzz_cmd(args) -> int:
    from rgg_ros.bundle import diffuser_env
    from rgg_ros.device import device_from_args
    from rgg_ros.fuzz.maze_fuzzer import FUZZ_DOMAIN_ID, RSS_GROWTH_BOUND_MB, FuzzConfig, format_report
    from rgg_ros.fuzz.run import run_fuzz
    from rgg_ros.planner_config import PlannerConfig, SamplerConfig

    from rgg_ros.domains import domain_for

    device_from_args(args)   # refused here if it is not there (the node would refuse it at configure)

    bundle = args.bundle or (domain_for(args.env).shipped_model if args.env else "maze2d-large")
    env = args.env or diffuser_env(bundle)
    closed_loop = domain_for(env).closed_loop
    sampler, n_steps = args.sampler, args.n_steps
    if not closed_loop or sampler is not None or n_steps is not None:   # Maze2D: DDIM-8 unless told
        sampler, n_steps = sampler or "ddim", 8 if n_steps is None else n_steps
        SamplerConfig(sampler, n_steps)   # refused here if the pair is invalid
    cfg = FuzzConfig(bundle=bundle, env=env, method=args.method, sampler=sampler, n_steps=n_steps,
                     cases=args.cases, seed=args.seed, max_seconds=args.max_seconds, simulator=not args.no_simulator,
                     domain_id=FUZZ_DOMAIN_ID if args.domain_id is None else args.domain_id, out_dir=args.out,
                     rss_growth_bound_mb=RSS_GROWTH_BOUND_MB if args.rss_bound_mb is None else args.rss_bound_mb,
                     device=args.device)
    if closed_loop:
        from rgg_ros.nodes.planner_parameters import bundle_planner_defaults

        d = bundle_planner_defaults(bundle, args.method, env)
        planner = (f"bundle {cfg.bundle}, task {env}, method {cfg.method or d.method}, sampler "
                   f"{cfg.sampler or d.sampler.sampler}-{cfg.n_steps if cfg.n_steps is not None else d.sampler.n_steps}")
        sims = f" and sim_bridge_node ({env}, lockstep)"
    else:
        planner = (f"bundle {cfg.bundle}, method {cfg.method or PlannerConfig().method}, sampler {cfg.sampler}"
                   f"{'-' + str(cfg.n_steps) if cfg.n_steps else ''}")
        sims = " and sim_bridge_node (plan_trajectory, plan)"
    print(f"fuzz: {cfg.cases} cases (seed {cfg.seed}) against planner_node ({planner})"
          f"{sims if cfg.simulator else ''}, ROS domain {cfg.domain_id}, discovery on localhost only", flush=True)
    report = run_fuzz(cfg, say=lambda text: print(text, flush=True))
    print(format_report(report))
    return 0 if report.ok else 1


def run_soak_cmd(args) -> int:
    from rgg_ros.cli.bench_soak_cmd import run_soak_command

    return run_soak_command(args)


def run_node(args) -> int:
    """``rgg bench node``: GetPlan and goal_pose latencies of a planner_node; with ``--preset`` or
    ``--n-samples``, the default planner first (the baseline) and then the one asked for, in the
    same command, side by side with their ratios."""
    from rgg_ros.device import device_from_args
    from rgg_ros.harness.node_bench import BENCH_DOMAIN_ID, bench_node
    from rgg_ros.planner_config import PlannerConfig, SamplerConfig

    bundle = args.bundle or args.env
    method = args.method or PlannerConfig().method
    SamplerConfig(args.sampler, args.n_steps)   # refused here if the pair is invalid
    device_from_args(args)                      # and a device this machine lacks
    params = {"bundle": bundle, "method": method, "sampler": args.sampler, "n_steps": args.n_steps}
    if args.device != "cpu":
        params["device"] = args.device
    if args.max_memory_mb is not None:
        params["max_memory_mb"] = args.max_memory_mb
    variant = dict(params)
    if args.preset:
        variant["preset"] = args.preset
        if not args.method:
            del variant["method"]   # the preset's method
    if args.n_samples is not None:
        variant["n_samples"] = args.n_samples
    runs = [("baseline", params), (_variant_name(args), variant)] if variant != params else [("", params)]
    domain = BENCH_DOMAIN_ID if args.domain_id is None else args.domain_id
    results = []
    for name, p in runs:
        print(f"{args.env}{' ' + name if name else ''}: planner_node ({', '.join(f'{k} {v}' for k, v in p.items())}) "
              f"in its own process, ROS domain {domain}", flush=True)
        results.append((name, bench_node(args.env, p, args.repeats, args.warmup, domain, args.out)))
    _print_node_results(results, args)
    return 0


def _variant_name(args) -> str:
    parts = ([f"preset {args.preset}"] if args.preset else []) + \
            ([f"n_samples {args.n_samples}"] if args.n_samples is not None else [])
    return ", ".join(parts)


def _print_node_results(results: list, args) -> None:
    """One row per run and path: the planner's own, the node's and the round trip's median, the
    round trip's p95; ratios to the first run where there are two."""
    from rgg_ros.harness.node_bench import PERCENTILE, Timings

    print(f"{'run':24s} {'path':18s} {'planner ms':>10s} {'node ms':>8s} {'node/planner':>12s} "
          f"{'round trip ms':>13s} {'p' + str(PERCENTILE) + ' round trip':>15s} {'p50 / base':>10s} "
          f"{'p' + str(PERCENTILE) + ' / base':>10s}")
    base = {}
    for run, r in results:
        for path, t in (("get_plan", r.service), ("goal_pose -> plan", r.goal)):
            own, in_node = Timings.stats(t.planner_ms)[0], Timings.stats(t.node_ms)[0]
            m, p = Timings.stats(t.round_trip_ms)
            base.setdefault(path, (m, p))
            ratios = f"{m / base[path][0]:10.3f} {p / base[path][1]:10.3f}" if len(results) > 1 else ""
            print(f"{run or '-':24s} {path:18s} {own:10.1f} {in_node:8.1f} {in_node / own:12.3f} {m:13.1f} "
                  f"{p:15.1f} {ratios}")
    print(f"(medians of {args.repeats} requests per path after {args.warmup} warm-up; planner: its own time for "
          f"the plan, node: request received to plan published, both from the node's /diagnostics; round "
          f"trip: as this client sees it, DDS included; ratios: to the first run, measured in the same command)")


def run_plan(args) -> int:
    """``rgg bench plan``: the bench of the env's family (``rgg_ros.families``)."""
    import torch

    from rgg_ros.device import device_from_args
    from rgg_ros.families import env_part

    device_from_args(args)   # a bad --device is refused before anything loads
    if args.threads:
        torch.set_num_threads(args.threads)
    return env_part(args.env, "plan_bench")(args, args.bundle or args.env)


def run_maze_plan(args, bundle) -> int:
    import torch

    from rgg_ros.bench.plan_bench import bench_plan
    from rgg_ros.device import device_from_args
    from rgg_ros.planner_factory import load_diffusion_bundle

    device = device_from_args(args)
    c = load_diffusion_bundle(bundle).config
    print(f"{args.env}: shipped H={c.horizon} stride={c.stride} ({c.knots} knots) T={c.diffusion.n_timesteps} "
          f"dim_mults={tuple(c.unet.dim_mults)}; paper H={c.horizon} stride=1 dim_mults=(1, 4, 8); "
          f"torch threads {torch.get_num_threads()}; device {device}")
    rows = bench_plan(bundle, repeats=args.repeats, fast_steps=args.fast_steps, include_paper=not args.no_paper,
                      device=device)
    base = next((r for r in rows if r.name.startswith("paper") and r.sampler.startswith("ddpm")), None)
    print("batch b: b trajectories sampled in one call (Diffuser: b plans; RGG/RGG+/gap-rank/batch-gap: one plan chosen among b)")
    print(f"{'configuration':28s} {'sampler':10s} {'batch 1 ms':>11s} {'batch 8 ms':>11s} {'x faster than paper (b1, b8)':>30s}")
    for r in rows:
        ratio = "" if base is None else f"{base.latency_ms[1] / r.latency_ms[1]:8.1f} {base.latency_ms[8] / r.latency_ms[8]:8.1f}"
        print(f"{r.name:28s} {r.sampler:10s} {r.latency_ms[1]:11.1f} {r.latency_ms[8]:11.1f} {ratio:>30s}")
    return 0


def run_stacking_plan(args, bundle) -> int:
    """Block stacking: one 128-step plan from an episode's first state, beside the reference model."""
    import torch

    from rgg_ros.bench.stacking_bench import REFERENCE_DIM, REFERENCE_T, bench_stacking_plan
    from rgg_ros.device import device_from_args
    from rgg_ros.domains import domain_for
    from rgg_ros.planner_factory import load_diffusion_bundle

    device = device_from_args(args)
    c = load_diffusion_bundle(bundle).config
    domain = domain_for(args.env)
    start = domain.episode_tasks(0, 1)[0].start
    print(f"{args.env}: shipped H={c.horizon} stride={c.stride} ({c.knots} knots) T={c.diffusion.n_timesteps} "
          f"dim={c.unet.dim} dim_mults={tuple(c.unet.dim_mults)}; reference H={c.horizon} stride=1 dim={REFERENCE_DIM} "
          f"T={REFERENCE_T}; torch threads {torch.get_num_threads()}; device {device}")
    rows = bench_stacking_plan(bundle, start, repeats=args.repeats, fast_steps=args.fast_steps,
                               include_reference=not args.no_paper, device=device)
    base = rows[-1] if not args.no_paper else None
    print("* the reference's DDPM is timed over 10 of its 1,000 steps and scaled (one network call per step)")
    print(f"{'configuration':32s} {'sampler':10s} {'one plan ms':>12s} {'x faster than reference':>24s}")
    for r in rows:
        ratio = "" if base is None else f"{base.latency_ms[1] / r.latency_ms[1]:.1f}"
        print(f"{r.name:32s} {r.sampler:10s} {r.latency_ms[1]:12.1f} {ratio:>24s}")
    return 0


def run_control_step(args, bundle) -> int:
    """Locomotion: latency per control step (one receding-horizon plan) at batch 1 and at the
    candidate count, beside the reference planner's (random weights)."""

    from rgg_ros.bench.control_step_bench import (LOW_LATENCY_CANDIDATES, LOW_LATENCY_STEPS, REFERENCE_CANDIDATES,
                                                  REFERENCE_DIM, bench_control_step, machine_description)
    from rgg_ros.device import device_from_args
    from rgg_ros.planner_factory import load_diffusion_bundle
    from rgg_ros.nodes.planner_parameters import bundle_planner_defaults

    device = device_from_args(args)
    c = load_diffusion_bundle(bundle).config
    print(f"{args.env}: shipped H={c.horizon} T={c.diffusion.n_timesteps} dim={c.unet.dim} "
          f"dim_mults={tuple(c.unet.dim_mults)}; reference dim={REFERENCE_DIM}, DDPM-{c.diffusion.n_timesteps}, "
          f"{REFERENCE_CANDIDATES} value-guided candidates; low-latency: the shipped models at DDIM-{LOW_LATENCY_STEPS}, "
          f"{LOW_LATENCY_CANDIDATES} candidates")
    g = bundle_planner_defaults(bundle, "diffuser").guidance
    print(f"shipped value guidance: {g.n_guide_steps} guide step(s) per denoising step at scale {g.alpha:g} "
          f"(Diffuser's: 2; 'reference guidance' rows: the same models with Diffuser's, RGG+'s TV gradient exact)")
    print(f"machine: {machine_description()}; device {device}")
    rows = bench_control_step(bundle, repeats=args.repeats, include_reference=not args.no_paper, device=device)
    base = rows[0].latency_ms[rows[0].candidates]      # the shipped Diffuser at its candidate count
    print("ms per control step (one plan from the current state): batch 1 = one candidate; batch N = the method's "
          "N candidates, the best kept; last column: batch N against the shipped diffuser's")
    print(f"{'configuration':32s} {'sampler':9s} {'batch 1 ms':>11s} {'N':>4s} {'batch N ms':>11s} {'x diffuser':>11s}")
    for r in rows:
        n_ms = r.latency_ms[r.candidates]
        print(f"{r.name:32s} {r.sampler:9s} {r.latency_ms[1]:11.1f} {r.candidates:4d} {n_ms:11.1f} {n_ms / base:11.2f}")
    return 0
