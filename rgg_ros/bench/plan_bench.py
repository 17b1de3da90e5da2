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
from rgg_ros.planner_factory import available_methods, make_planner
from rgg_ros.methods.selection import Selection
from rgg_ros.planner import Planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig

PAPER_T = {"maze2d-umaze": 64, "maze2d-medium": 256, "maze2d-large": 256}


@dataclass
class BenchRow:
    name: str
    sampler: str
    latency_ms: dict[int, float]  # batch size -> median milliseconds for one plan_batch call


def paper_planner(shipped: Planner, sampler: SamplerConfig) -> Planner:
    cfg = shipped.config
    paper = replace(cfg, stride=1, unet=UNetConfig(dim=32, dim_mults=(1, 4, 8)),
                    diffusion=DiffusionConfig(n_timesteps=PAPER_T[cfg.env]))
    torch.manual_seed(0)
    return Planner(DiffuserConfig.from_dict(paper.to_dict()), build_diffusion(paper), shipped.normalizer,
                   shipped.domain, PlannerConfig(method="diffuser", sampler=sampler), Selection(), "paper-random",
                   device=shipped.device)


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


def bench_plan(bundle, batches=(1, 8), repeats: int = 5, fast_steps: int = 8,
               paper_repeats: int = 3, include_paper: bool = True, device=None) -> list[BenchRow]:
    """Every method the node serves for ``bundle``, each with DDPM over every step and DDIM-``fast_steps``,
    on ``device`` (default CPU)."""
    samplers = (SamplerConfig("ddpm", 0), SamplerConfig("ddim", fast_steps))
    rows = []
    configs = [(f"shipped {method}", make_planner(bundle, PlannerConfig(method=method, sampler=sampler),
                                                  device=device), repeats)
               for method in available_methods(bundle) for sampler in samplers]
    if include_paper:
        shipped = configs[0][1]
        configs += [("paper diffuser (random w.)", paper_planner(shipped, sampler), paper_repeats)
                    for sampler in samplers]
    g = configs[0][1].domain.geometry
    cells = g.open_cells
    start = np.concatenate([g.cell_to_world(cells[0]), [0.0, 0.0]])
    goal = g.cell_to_world(cells[-1])
    for name, planner, reps in configs:
        sampler = planner.sampler
        label = sampler.sampler + f"-{sampler.n_steps or planner.diffusion.n_timesteps}"
        rows.append(BenchRow(name, label, {b: time_plan(planner, b, reps, start, goal) for b in batches}))
    return rows
