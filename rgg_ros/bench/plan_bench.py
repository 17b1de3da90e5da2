"""Plan latency of the shipped configuration beside the paper's, in the same process.

The paper's configuration (Diffuser's Maze2D settings: every state planned, T = 256 for Medium
and Large, dim_mults (1, 4, 8)) is built with random weights: latency does not depend on them.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, replace

import numpy as np
import torch

from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.model_config import DiffuserConfig
from rgg_ros.planner import Planner, SamplerConfig

PAPER_T = {"maze2d-umaze": 64, "maze2d-medium": 256, "maze2d-large": 256}


@dataclass
class BenchRow:
    name: str
    sampler: str
    latency_ms: dict[int, float]  # batch size -> median milliseconds for one plan_batch call


def paper_planner(shipped: Planner) -> Planner:
    cfg = shipped.config
    paper = replace(cfg, stride=1, unet=UNetConfig(dim=32, dim_mults=(1, 4, 8)),
                    diffusion=DiffusionConfig(n_timesteps=PAPER_T[cfg.env]))
    torch.manual_seed(0)
    return Planner(DiffuserConfig.from_dict(paper.to_dict()), build_diffusion(paper), "paper-random")


def time_plan(planner: Planner, batch: int, repeats: int, start, goal) -> float:
    """Median ms of one call that samples ``batch`` trajectories: ``batch`` Diffuser plans, or for
    RGG / RGG+ / gap-rank / batch-gap one plan chosen among ``batch`` candidates (the same sampling work)."""
    if planner.method == "diffuser":
        def call(seed):
            planner.plan_batch(np.repeat(start[None], batch, 0), np.repeat(goal[None], batch, 0), seed=seed)
    else:
        def call(seed):
            planner.plan(start, goal, seed=seed, n_samples=batch)
    call(0)  # warm-up
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        call(r)
        times.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(times)


def guided_variants(shipped: Planner) -> list[tuple[str, Planner]]:
    """RGG and RGG+ (paper defaults) sharing the shipped weights, when a gap predictor exists."""
    from rgg_ros.guidance.gap_bundle import default_gap_bundle, load_gap_predictor
    from rgg_ros.guidance.rgg_guidance import RGGConfig
    from rgg_ros.planner import RGG_PLUS_DEFAULT_LAMBDA

    try:
        predictor, gap_id = load_gap_predictor(default_gap_bundle(shipped.config.env), shipped)
    except ValueError:
        return []
    return [(method, Planner(shipped.config, shipped.diffusion, shipped.bundle_id, shipped.sampler, predictor,
                             RGGConfig(lam=lam), method, gap_id))
            for method, lam in (("rgg", 0.0), ("rgg+", RGG_PLUS_DEFAULT_LAMBDA))]


def ranking_variants(shipped: Planner) -> list[tuple[str, Planner]]:
    """gap-rank (unguided candidates ranked by their measured restoration gap) and batch-gap (by
    the gap read against the other candidates): neither needs anything beside the bundle."""
    from rgg_ros.guidance.ranking import BATCH_GAP_RANKING, GAP_RANKING, BatchGapRanker, GapRanker

    rankers = ((GAP_RANKING, GapRanker(shipped.diffusion, normalizer=shipped.normalizer)),
               (BATCH_GAP_RANKING, BatchGapRanker(action_dim=shipped.config.action_dim)))
    return [(name, Planner(shipped.config, shipped.diffusion, shipped.bundle_id, shipped.sampler,
                           method=name, ranker=ranker)) for name, ranker in rankers]


def bench_plan(shipped: Planner, batches=(1, 8), repeats: int = 5, fast_steps: int = 8,
               paper_repeats: int = 3, include_paper: bool = True) -> list[BenchRow]:
    g = shipped.geometry
    cells = g.open_cells
    start = np.concatenate([g.cell_to_world(cells[0]), [0.0, 0.0]])
    goal = g.cell_to_world(cells[-1])
    rows = []
    configs = [("shipped diffuser", shipped, SamplerConfig("ddpm"), repeats),
               ("shipped diffuser", shipped, SamplerConfig("ddim", fast_steps), repeats)]
    for method, planner in guided_variants(shipped) + ranking_variants(shipped):
        configs += [(f"shipped {method}", planner, SamplerConfig("ddpm"), repeats),
                    (f"shipped {method}", planner, SamplerConfig("ddim", fast_steps), repeats)]
    if include_paper:
        paper = paper_planner(shipped)
        configs += [("paper diffuser (random w.)", paper, SamplerConfig("ddpm"), paper_repeats),
                    ("paper diffuser (random w.)", paper, SamplerConfig("ddim", fast_steps), paper_repeats)]
    for name, planner, sampler, reps in configs:
        planner.sampler = sampler
        label = sampler.sampler + (f"-{sampler.n_steps}" if sampler.n_steps else f"-{planner.diffusion.n_timesteps}")
        rows.append(BenchRow(name, label, {b: time_plan(planner, b, reps, start, goal) for b in batches}))
    return rows
