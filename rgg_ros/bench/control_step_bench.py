"""Per-control-step latency of a closed-loop (locomotion) planner, beside the reference's.

A receding-horizon planner plans once per control step, so its latency is the cost of a step. It
is timed at batch 1 (one candidate) and at the candidate count (the plan a method actually
serves), for every method the bundle can plan with, and for the reference configuration built
with random weights (Diffuser's U-Net width 32, value-guided, DDPM over all T steps, 64
candidates, run eagerly as the reference code runs): latency does not depend on the weights.

Every configuration is timed in the same rounds, one plan each per round, so that a machine whose
speed drifts (a shared host) slows all rows alike and the ratios between rows hold.
"""
from __future__ import annotations

import os
import platform
import statistics
import time
from dataclasses import dataclass, replace
from functools import partial

import torch

from rgg_ros.bench.plan_bench import BenchRow
from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.diffusion.traced_inference import TRACE_AFTER_CALLS
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.guidance.value_function import ValueFunction
from rgg_ros.planner_factory import available_methods
from rgg_ros.planner_factory import make_planner as _make_planner
from rgg_ros.methods.diffuser import ValueSelection
from rgg_ros.guidance.value_guidance import ValueGuide
from rgg_ros.model_config import DiffuserConfig
from rgg_ros.nodes.planner_parameters import bundle_planner_defaults
from rgg_ros.planner import Planner
from rgg_ros.planner_config import SamplerConfig, SelectionConfig

REFERENCE_DIM = 32          # Diffuser's locomotion U-Net width
REFERENCE_CANDIDATES = 64   # plans per control step in the reference planner
# A cheaper setting for a robot that needs a shorter control step: fewer DDIM steps and candidates
# (what it costs in score is measured with `rgg eval --n-steps 4 --n-samples 4`)
LOW_LATENCY_STEPS = 4
LOW_LATENCY_CANDIDATES = 4
LOW_LATENCY_METHODS = ("diffuser", "rgg+")
# plans before timing a fast planner: enough for every network's input signature to be traced (a
# control loop's steady state; the one-off trace costs are left out)
WARM_UP_PLANS = TRACE_AFTER_CALLS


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
                   ValueSelection(ValueGuide(value, pc.guidance)), "reference-random", value_function=value,
                   inference="eager", device=shipped.device)


def machine_description() -> str:
    """The CPU, its core count and torch's threads: latencies from different machines differ by far more
    than the configurations compared here, so every table says where it was measured."""
    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            model = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), model)
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, torch {torch.__version__} with {torch.get_num_threads()} thread(s)"


def time_steps(timed: list[tuple[Planner, int, int]], start) -> list[float]:
    """Median ms of one control step for each (planner, candidates, repeats): one plan from ``start``
    chosen among that many candidates, every entry timed once per round."""
    for planner, n, _ in timed:
        for seed in range(WARM_UP_PLANS if planner.inference == "fast" else 1):
            planner.plan(start, seed=seed, n_samples=n)
    times = [[] for _ in timed]
    for r in range(max(reps for *_, reps in timed)):
        for i, (planner, n, reps) in enumerate(timed):
            if r < reps:
                t0 = time.perf_counter()
                planner.plan(start, seed=WARM_UP_PLANS + r, n_samples=n)
                times[i].append(1e3 * (time.perf_counter() - t0))
    return [statistics.median(t) for t in times]


def low_latency_config(config):
    """The shipped planner config with LOW_LATENCY_STEPS DDIM steps and LOW_LATENCY_CANDIDATES candidates."""
    return replace(config, sampler=replace(config.sampler, n_steps=LOW_LATENCY_STEPS),
                   selection=replace(config.selection, n_samples=LOW_LATENCY_CANDIDATES))


def bench_control_step(bundle, repeats: int = 5, include_reference: bool = True,
                       reference_repeats: int = 2, include_low_latency: bool = True, device=None) -> list[StepRow]:
    """Every configuration's step latency, on ``device`` (default CPU)."""
    make_planner = partial(_make_planner, device=device)
    defaults = {m: bundle_planner_defaults(bundle, m) for m in available_methods(bundle)}
    planners = [(f"shipped {m}", make_planner(bundle, cfg), repeats) for m, cfg in defaults.items()]
    # the same configurations run eagerly: what fast inference (traces, small-batch kernels) buys
    planners += [(f"shipped {m}, eager", make_planner(bundle, defaults[m], inference="eager"), repeats)
                 for m in LOW_LATENCY_METHODS if m in defaults]
    # where the shipped guidance deviates for latency: the reference's (two guide steps, exact TV) beside it
    reference = {m: bundle_planner_defaults(bundle, m, latency_bound=False) for m in LOW_LATENCY_METHODS if m in defaults}
    planners += [(f"reference guidance {m}", make_planner(bundle, cfg), repeats)
                 for m, cfg in reference.items() if cfg != defaults[m]]
    if "rgg+" in defaults and defaults["rgg+"].guidance.tv_mode == "exact":
        # the same gradient without a second backward pass (saliency rows)
        fd = replace(defaults["rgg+"], guidance=replace(defaults["rgg+"].guidance, tv_mode="finite_difference"))
        planners.append(("shipped rgg+, finite-diff. TV", make_planner(bundle, fd), repeats))
    if include_low_latency:
        planners += [(f"low-latency {m}", make_planner(bundle, low_latency_config(defaults[m])), repeats)
                     for m in LOW_LATENCY_METHODS if m in defaults]
    if include_reference:
        planners.append(("reference diffuser (random w.)", reference_planner(planners[0][1]), reference_repeats))
    start = planners[0][1].domain.episode_tasks(0, 1)[0].start
    timed = [(planner, n, reps) for _, planner, reps in planners for n in sorted({1, planner.n_samples})]
    medians = iter(time_steps(timed, start))
    rows = []
    for name, planner, _ in planners:
        s = planner.sampler
        label = f"{s.sampler}-{s.n_steps or planner.diffusion.n_timesteps}"
        latency = {n: next(medians) for n in sorted({1, planner.n_samples})}
        rows.append(StepRow(name, label, latency, candidates=planner.n_samples))
    return rows
