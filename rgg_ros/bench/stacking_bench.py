"""Latency of one 128-step stacking plan, shipped configuration beside the reference's.

The reference stacking model (Diffuser's kuka config: U-Net width 128, T = 1000, every one of the
128 steps planned) is built with random weights, since latency does not depend on them. Its
1,000-step DDPM sampler is timed over ``reference_steps`` denoising steps and scaled to 1,000
(each step is one network call of the same cost); the printout says so.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np
import torch

from rgg_ros.bench.plan_bench import BenchRow
from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.planner_factory import available_methods, make_planner
from rgg_ros.methods.selection import Selection
from rgg_ros.model_config import DiffuserConfig
from rgg_ros.planner import Planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig

REFERENCE_DIM = 128
REFERENCE_T = 1000
BENCHED = ("diffuser", "rgg", "rgg+")


def reference_planner(shipped: Planner, timed_steps: int) -> Planner:
    cfg = replace(shipped.config, stride=1, unet=UNetConfig(dim=REFERENCE_DIM, dim_mults=(1, 2, 4, 8)),
                  diffusion=DiffusionConfig(n_timesteps=REFERENCE_T))
    cfg = DiffuserConfig.from_dict(cfg.to_dict())
    torch.manual_seed(0)
    return Planner(cfg, build_diffusion(cfg), shipped.normalizer, shipped.domain,
                   PlannerConfig(method="diffuser", sampler=SamplerConfig("ddim", timed_steps)), Selection(),
                   "reference-random", device=shipped.device)


def time_one_plan(planner: Planner, start: np.ndarray, repeats: int) -> float:
    planner.plan(start, seed=0)     # warm-up
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        planner.plan(start, seed=r + 1)
        times.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(times)


def bench_stacking_plan(bundle, start: np.ndarray, repeats: int = 5, fast_steps: int = 8,
                        reference_steps: int = 10, include_reference: bool = True, device=None) -> list[BenchRow]:
    """One plan from ``start`` per method the bundle serves (DDIM-``fast_steps``), and the reference,
    on ``device`` (default CPU)."""
    rows = []
    shipped = None
    for method in [m for m in available_methods(bundle) if m in BENCHED]:
        defaults = make_planner(bundle, PlannerConfig(method="diffuser")).domain.planner_defaults(method)
        planner = make_planner(bundle, replace(defaults, sampler=SamplerConfig("ddim", fast_steps)), device=device)
        shipped = shipped or planner
        rows.append(BenchRow(f"shipped {method}", f"ddim-{fast_steps}", {1: time_one_plan(planner, start, repeats)}))
    if include_reference:
        ref = reference_planner(shipped, reference_steps)
        ms = time_one_plan(ref, start, max(1, repeats // 2)) * REFERENCE_T / reference_steps
        rows.append(BenchRow("reference diffuser (random w.)", f"ddpm-{REFERENCE_T}*", {1: ms}))
    return rows
