"""Per-control-step latency of a closed-loop (locomotion) planner, beside the reference's.

A receding-horizon planner plans once per control step, so its latency is the cost of a step. It
is timed at batch 1 (one candidate) and at the candidate count (the plan a method actually
serves), for every method the bundle can plan with, and for the reference configuration built
with random weights (Diffuser's U-Net width 32, value-guided, DDPM over all T steps, 64
candidates): latency does not depend on the weights.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, replace

import torch

from rgg_ros.bench.plan_bench import BenchRow
from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.guidance.value_function import ValueFunction
from rgg_ros.methods import available_methods, make_planner
from rgg_ros.methods.diffuser import ValueSelection
from rgg_ros.guidance.value_guidance import ValueGuide
from rgg_ros.model_config import DiffuserConfig
from rgg_ros.planner import Planner
from rgg_ros.planner_config import SamplerConfig, SelectionConfig

REFERENCE_DIM = 32          # Diffuser's locomotion U-Net width
REFERENCE_CANDIDATES = 64   # plans per control step in the reference planner


@dataclass
class StepRow(BenchRow):
    candidates: int = 1


def reference_planner(shipped: Planner) -> Planner:
    """The reference planner at this bundle's plan shape: width 32, DDPM over every step, 64
    value-guided candidates (random weights)."""
    cfg = replace(shipped.config, unet=UNetConfig(dim=REFERENCE_DIM, dim_mults=shipped.config.unet.dim_mults))
    cfg = DiffuserConfig.from_dict(cfg.to_dict())
    torch.manual_seed(0)
    value = ValueFunction(cfg.transition_dim, cfg.knots, cfg.unet).eval().requires_grad_(False)
    pc = shipped.planner_config
    pc = replace(pc, method="diffuser", sampler=SamplerConfig("ddpm", 0),
                 selection=SelectionConfig(n_samples=REFERENCE_CANDIDATES))
    return Planner(cfg, build_diffusion(cfg), shipped.normalizer, shipped.domain, pc,
                   ValueSelection(ValueGuide(value, pc.guidance)), "reference-random", value_function=value)


def time_step(planner: Planner, start, n_samples: int, repeats: int) -> float:
    """Median ms of one control step: one plan from ``start`` chosen among ``n_samples`` candidates."""
    planner.plan(start, seed=0, n_samples=n_samples)   # warm-up (and the dynamics check's first use)
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        planner.plan(start, seed=r + 1, n_samples=n_samples)
        times.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(times)


def bench_control_step(bundle, repeats: int = 5, include_reference: bool = True,
                       reference_repeats: int = 2) -> list[StepRow]:
    planners = [(f"shipped {m}", make_planner(bundle, _defaults(bundle, m)), repeats)
                for m in available_methods(bundle)]
    if include_reference:
        planners.append(("reference diffuser (random w.)", reference_planner(planners[0][1]), reference_repeats))
    start = planners[0][1].domain.episode_tasks(0, 1)[0].start
    rows = []
    for name, planner, reps in planners:
        n = planner.n_samples
        s = planner.sampler
        label = f"{s.sampler}-{s.n_steps or planner.diffusion.n_timesteps}"
        rows.append(StepRow(name, label, {1: time_step(planner, start, 1, reps), n: time_step(planner, start, n, reps)},
                            candidates=n))
    return rows


def _defaults(bundle, method: str):
    from rgg_ros.bundle import read_config, resolve_bundle
    from rgg_ros.domains import domain_for

    return domain_for(read_config(resolve_bundle(bundle))["model"]["env"]).planner_defaults(method)
