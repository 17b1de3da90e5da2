"""The plans every restoration-gap command measures: their options, and the planner, dataset and
plans they share (``rgg gaps``, ``rgg research gap-options``, ``rgg research gap-threshold``).

Plans are Diffuser plans from dataset start/goal pairs (start: a recorded state; goal: a recorded
expert goal, at rest; rows drawn uniformly with --seed), or plans written earlier by --save-plans
(--from-plans). --seed derives independent streams for the pairs, the plan samples and the gap noise.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path

from rgg_ros.cli.dataset_source import add_dataset_arguments, ensure_dataset

SEED_STREAMS = ("pairs", "plans", "gap")


def add_plan_arguments(p, default_plans: int) -> None:
    from rgg_ros.guidance.restoration_gap import DIMS, DISTANCES, REDUCTIONS, SAMPLERS, UNITS, GapConfig
    from rgg_ros.guidance.sample_quality import FEATURES, QualityConfig

    gap, quality = GapConfig(), QualityConfig()
    p.add_argument("--bundle", default="maze2d-large", help="Diffuser bundle name or path")
    add_dataset_arguments(p, "start/goal pairs and real windows", sources=True)
    p.add_argument("--plans", type=int, default=default_plans, help=f"plans to draw (default {default_plans})")
    p.add_argument("--seed", type=int, default=0, help="start/goal pairs, plan samples and gap noise")
    p.add_argument("--plan-sampler", default="ddpm", choices=SAMPLERS, help="how the plans are drawn")
    p.add_argument("--plan-steps", type=int, help="ddim steps of the plan sampler (default all T)")
    p.add_argument("--t-hat", type=float, default=gap.t_hat)
    p.add_argument("--n-samples", type=int, default=gap.n_samples)
    p.add_argument("--restore-sampler", default=gap.sampler, choices=SAMPLERS)
    p.add_argument("--restore-steps", type=int, default=gap.n_steps, help="ddim restore steps (ddpm: all)")
    p.add_argument("--reduction", default=gap.reduction, choices=REDUCTIONS)
    p.add_argument("--dims", default=gap.dims, choices=DIMS)
    p.add_argument("--distance", default=gap.distance, choices=DISTANCES)
    p.add_argument("--units", default=gap.units, choices=UNITS)
    p.add_argument("--chunk-size", type=int, default=gap.chunk_size, help="plans x samples per denoise call")
    p.add_argument("--k", type=int, default=quality.k, help="k-NN of realism / rarity")
    p.add_argument("--n-real", type=int, default=quality.n_real, help="real windows for realism / rarity")
    p.add_argument("--features", default=quality.features, choices=FEATURES, help="realism / rarity features")
    p.add_argument("--n-boot", type=int, default=1000, help="bootstrap resamples of each AUROC")
    p.add_argument("--from-plans", help="plans .npz written by --save-plans instead of drawing new ones")
    p.add_argument("--save-plans", help="write the plans (normalized and world), labels and scores (.npz)")
    p.add_argument("--out", required=True, help="results JSON (PNGs go beside it)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--no-progress", action="store_true")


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


def derived_seeds(seed) -> dict[str, int]:
    """Independent streams for pairs, plan samples and gap noise, all derived from --seed."""
    import numpy as np

    children = np.random.SeedSequence(seed).spawn(len(SEED_STREAMS))
    return {name: int(c.generate_state(1)[0]) for name, c in zip(SEED_STREAMS, children)}


@dataclass
class GapPlans:
    """What every restoration-gap command starts from."""
    planner: object
    arrays: dict
    seeds: dict
    plans: object       # evaluation.gap_detection.Plans
    data: Path


def open_gap_source(args) -> tuple:
    """(planner, dataset path, arrays, plans of --from-plans or None) of the flags."""
    import torch

    from rgg_ros.evaluation.gap_detection import load_plans
    from rgg_ros.planner import SamplerConfig
    from rgg_ros.planner_factory import load_planner
    from sim_bridge.data.dataset_io import load_dataset

    torch.set_num_threads(args.threads)
    planner = load_planner(args.bundle, SamplerConfig(args.plan_sampler, args.plan_steps))
    data = ensure_dataset(planner.config.env, args.data, args.data_steps, progress=not args.no_progress,
                          dataset=getattr(args, "dataset", None))
    arrays, _ = load_dataset(data)
    loaded = None
    if args.from_plans:
        loaded = load_plans(args.from_plans)
        if loaded.normalized.shape[1] != planner.config.knots:
            raise ValueError(f"{args.from_plans}: plans of {loaded.normalized.shape[1]} knots, "
                             f"{args.bundle} plans {planner.config.knots}")
    return planner, data, arrays, loaded


def draw_study_plans(planner, arrays, n: int, seeds: dict, progress: bool = False):
    """n Diffuser plans from dataset start/goal pairs, with the pair and sample streams of ``seeds``."""
    import numpy as np

    from rgg_ros.evaluation.gap_detection import dataset_start_goal_pairs, generate_plans

    starts, goals = dataset_start_goal_pairs(arrays, planner.domain.geometry, n, np.random.default_rng(seeds["pairs"]))
    return generate_plans(planner, starts, goals, seeds["plans"], progress=progress)


def load_gap_plans(args) -> GapPlans:
    planner, data, arrays, loaded = open_gap_source(args)
    seeds = derived_seeds(args.seed)
    plans = loaded if loaded is not None else draw_study_plans(planner, arrays, args.plans, seeds,
                                                               progress=not args.no_progress)
    return GapPlans(planner, arrays, seeds, plans, data)


# ---------------------------------------------------------------------- chunks (rgg gaps --plan-chunk)
def chunk_seeds(seed: int, index: int) -> dict[str, int]:
    """The streams of chunk ``index``: chunk 0 has --seed's own (so one chunk of all plans is the
    unchunked run), chunk i > 0 those of SeedSequence([seed, i])."""
    return derived_seeds(seed) if index == 0 else derived_seeds([seed, index])


def plan_chunks(n: int, chunk: int | None) -> list[tuple[int, int, int]]:
    """(index, first plan, end) of every chunk; ``chunk`` None: one chunk of all n."""
    size = n if not chunk else chunk
    return [(i, a, min(a + size, n)) for i, a in enumerate(range(0, n, max(size, 1)))]


@dataclass
class GapChunkContext:
    planner: object
    arrays: dict
    loaded: object          # plans of --from-plans, or None
    gap_cfg: object
    seed: int
    execute: bool
    data: Path


def gap_chunk_context(args) -> GapChunkContext:
    planner, data, arrays, loaded = open_gap_source(args)
    return GapChunkContext(planner, arrays, loaded, gap_config(args), args.seed, not args.no_execute, data)


def gap_chunk(ctx: GapChunkContext, job: tuple[int, int, int]) -> dict:
    """Plans [a, b) with their gaps (and executions): chunk i depends only on the seed and i."""
    import time

    from rgg_ros.evaluation import gap_detection as gd

    i, a, b = job
    seeds = chunk_seeds(ctx.seed, i)
    t0 = time.perf_counter()
    plans = gd.slice_plans(ctx.loaded, a, b) if ctx.loaded is not None else \
        draw_study_plans(ctx.planner, ctx.arrays, b - a, seeds)
    t1 = time.perf_counter()
    gaps, _ = gd.compute_gaps(ctx.planner, plans.normalized, ctx.gap_cfg, seeds["gap"])
    t2 = time.perf_counter()
    executed = gd.execute_plans(ctx.planner.config.env, plans, ctx.planner.config.stride) if ctx.execute else None
    return {"plans": plans, "gaps": gaps, "executed": executed,
            "seconds": {"plan": t1 - t0, "gap": t2 - t1, "execute": time.perf_counter() - t2}}


def measure_chunked(args, runner=None) -> tuple[GapPlans, object, dict | None, dict]:
    """(plans, gaps, executions or None, seconds per stage) of every chunk, in plan order."""
    import numpy as np

    from rgg_ros.evaluation import gap_detection as gd
    from rgg_ros.scale.ray_chunks import ChunkRunner

    ctx = gap_chunk_context(args)
    n = len(ctx.loaded.starts) if ctx.loaded is not None else args.plans
    jobs = plan_chunks(n, getattr(args, "plan_chunk", None))
    parts = (runner or ChunkRunner()).map(gap_chunk, jobs, context=ctx, desc="gaps", unit="plan",
                                          weights=[b - a for _, a, b in jobs], progress=not args.no_progress)
    plans = gd.concat_plans([p["plans"] for p in parts])
    executed = None if not ctx.execute else {k: np.concatenate([p["executed"][k] for p in parts])
                                             for k in parts[0]["executed"]}
    seconds = {k: sum(p["seconds"][k] for p in parts) for k in ("plan", "gap", "execute")}
    common = GapPlans(ctx.planner, ctx.arrays, derived_seeds(args.seed), plans, ctx.data)
    return common, np.concatenate([p["gaps"] for p in parts]), executed, seconds


def save_plans_file(path, plans, **extra) -> None:
    from rgg_ros.evaluation.gap_detection import save_plans

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_plans(path, plans, **extra)


def write_json(path: str | Path, obj) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(obj, indent=1))


def header(args, common: GapPlans) -> dict:
    """The provenance every restoration-gap result JSON starts with."""
    cfg = common.planner.config
    return {"bundle": str(args.bundle), "bundle_sha256": common.planner.bundle_id, "env": cfg.env,
            "knots": cfg.knots, "stride": cfg.stride, "data": str(common.data),
            "seed": args.seed, "derived_seeds": common.seeds, "from_plans": args.from_plans,
            "plan_sampler": {"sampler": args.plan_sampler, "n_steps": args.plan_steps}}


def format_auroc(a: dict) -> str:
    return f"{a['value']:.3f} [{a['ci95'][0]:.3f}, {a['ci95'][1]:.3f}]"
