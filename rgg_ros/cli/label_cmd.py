"""Label Diffuser plans with their restoration gap (synthetic data for the gap predictor).

Chunks are written atomically into --out; re-running the same command skips finished chunks, so
a killed run loses at most one chunk. --guide-gap-bundle G --guide-alpha A labels the plans that
RGG guidance with predictor G produces (a named deviation: data from where the guidance goes).
--workers N / --ray-address compute the chunks as Ray tasks; this process writes them, the same
files as a serial run (docs/scale-out.md). --device plans and restores on a GPU (every worker
builds its planner there).
"""
from __future__ import annotations

from rgg_ros.cli.dataset_source import add_dataset_arguments, ensure_dataset
from rgg_ros.device import add_device_argument, device_from_args
from rgg_ros.scale.ray_chunks import add_scale_arguments

HELP = "label Diffuser plans with their restoration gap (chunked, resumable)"


def add_arguments(p) -> None:
    p.add_argument("--bundle", required=True, help="diffusion bundle (name or path)")
    add_dataset_arguments(p, "start/goal pairs", sources=True)
    p.add_argument("--plans", type=int, default=20_000)
    p.add_argument("--chunk-size", type=int, default=500)
    p.add_argument("--batch-size", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--sampler", choices=("ddpm", "ddim"),
                   help="sampler of the labelled plans (default: the domain's planner's, Maze2D ddim)")
    p.add_argument("--n-steps", type=int, help="ddim steps of the labelled plans (default: the domain's, Maze2D 8)")
    p.add_argument("--gap-reading", help="the domain's named gap reading (locomotion: official, the default, or "
                                         "fast); the --gap-* flags below adjust it")
    p.add_argument("--restore-steps", type=int, help="steps of the restoration (default: GapConfig's)")
    p.add_argument("--gap-samples", type=int, help="Monte Carlo samples per gap (default: GapConfig's)")
    p.add_argument("--gap-dims", choices=("all", "positions"), help="dims of the gap (default: GapConfig's)")
    p.add_argument("--gap-distance", choices=("whole", "worst_transition", "worst_step"),
                   help="whole plan or worst transition (default: GapConfig's)")
    p.add_argument("--gap-reduction", choices=("mean_l2", "min_sq", "median_l2"),
                   help="over the restorations: the paper's mean L2, the official code's min (default: the domain's)")
    p.add_argument("--candidates-per-task", type=int, default=1,
                   help="plans per start/goal pair (1: the paper's; >1 for --target task_relative)")
    p.add_argument("--guide-gap-bundle", help="label RGG-guided plans: the gap predictor that guides them")
    p.add_argument("--guide-alpha", type=float, help="alpha of that guidance (needs --guide-gap-bundle)")
    p.add_argument("--out", required=True)
    p.add_argument("--threads", type=int, default=1, help="torch threads (per worker with --workers)")
    p.add_argument("--no-progress", action="store_true")
    add_device_argument(p)
    add_scale_arguments(p)


def run(args) -> int:
    from rgg_ros.guidance.labelling import label_plans
    from rgg_ros.scale.ray_chunks import ChunkRunner, scale_from_args, worker_spec

    planner, arrays, meta, data, cfg, gap_cfg = label_context(args)
    runner = ChunkRunner(scale_from_args(args), setup=worker_context, spec=worker_spec(args, data=str(data)))
    manifest = label_plans(planner, arrays, meta["content_sha256"], args.out, cfg, gap_cfg,
                           progress=not args.no_progress, runner=runner)
    chunks = manifest["chunks"].values()
    secs = sum(c["seconds"] for c in chunks)
    done = len(manifest["chunks"]) * cfg.chunk_size
    print(f"{done} plans labelled in {args.out} ({done / max(secs, 1e-9):.1f} plans/s while labelling), "
          f"artifact rate {sum(c['artifact_rate'] for c in chunks) / max(len(chunks), 1):.3f}")
    return 0


def worker_context(spec) -> tuple:
    """What a Ray worker labels chunks with: (planner, arrays, label config, gap config)."""
    planner, arrays, _, _, cfg, gap_cfg = label_context(spec)
    return planner, arrays, cfg, gap_cfg


def label_context(args) -> tuple:
    """(planner, arrays, dataset meta, dataset path, LabelConfig, GapConfig) of the flags."""
    from dataclasses import replace

    import torch

    from rgg_ros.guidance.labelling import LabelConfig
    from rgg_ros.planner import SamplerConfig
    from rgg_ros.planner_factory import load_planner

    from rgg_ros.bundle import diffuser_env
    from rgg_ros.domains import domain_for
    from rgg_ros.planner_factory import make_planner
    from rgg_ros.planner_config import PlannerConfig

    device = device_from_args(args)
    torch.set_num_threads(args.threads)
    domain = domain_for(diffuser_env(args.bundle))
    defaults = domain.planner_defaults()
    kind = args.sampler or defaults.sampler.sampler
    steps = args.n_steps or (defaults.sampler.steps if kind == defaults.sampler.sampler else 8)
    sampler = SamplerConfig(kind, steps if kind == "ddim" else None)
    if (args.guide_gap_bundle is None) != (args.guide_alpha is None):
        raise ValueError("--guide-gap-bundle and --guide-alpha go together (guided labels need both)")
    if args.guide_gap_bundle:
        guided = PlannerConfig(method="rgg", sampler=sampler, guidance=replace(defaults.guidance, alpha=args.guide_alpha))
        planner = make_planner(args.bundle, guided, gap_bundle=args.guide_gap_bundle, device=device)
    elif domain.value_guided:  # RGG's locomotion labels: the value-guided Diffuser's own plans
        planner = make_planner(args.bundle, replace(defaults, sampler=sampler), gap_bundle=None, device=device)
    else:
        planner = load_planner(args.bundle, sampler, device=device)
    data = ensure_dataset(planner.config.env, args.data, args.data_steps, progress=not args.no_progress,
                          dataset=getattr(args, "dataset", None))
    arrays, meta = planner.domain.read_dataset(data)
    gap_cfg = planner.domain.gap_config(args.gap_reading)
    if args.gap_reduction:
        gap_cfg = replace(gap_cfg, reduction=args.gap_reduction)
    if args.restore_steps:
        gap_cfg = replace(gap_cfg, n_steps=args.restore_steps)
    if args.gap_samples:
        gap_cfg = replace(gap_cfg, n_samples=args.gap_samples)
    if args.gap_dims:
        gap_cfg = replace(gap_cfg, dims=args.gap_dims)
    if args.gap_distance:
        gap_cfg = replace(gap_cfg, distance=args.gap_distance)
    cfg = LabelConfig(plans=args.plans, chunk_size=args.chunk_size, seed=args.seed, batch_size=args.batch_size,
                      candidates_per_task=args.candidates_per_task)
    return planner, arrays, meta, data, cfg, gap_cfg
