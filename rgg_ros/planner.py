"""The one planning facade: ``make_planner(bundle, PlannerConfig(...)).plan(start, goal) -> Plan``
(``plan(start)`` in a domain without goals).

Nodes, the CLI, evaluation and benchmarks all plan through this class, so input checks, samplers
and timing are the same everywhere. What a task is comes from the injected domain (checks,
conditioning, feasibility, execution); how candidates are guided and chosen from the method
(``rgg_ros.methods``); ``rgg_ros.planner_factory`` assembles one from a bundle. Pure
torch/numpy: no ROS, no simulator.

Its networks run on ``device`` (CPU by default; ``rgg_ros.device``): starts and goals go there
from numpy, plans come back to numpy on the CPU. The noise is drawn from a CPU generator and
moved, so a seed draws the same noise on every device (a plan on CPU is the one it always was;
on a GPU it differs from it by the device's float rounding only).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from rgg_ros.action_bounds import clip_to_bounds
from rgg_ros.device import resolve_device
from rgg_ros.diffusion.normalizers import trailing_dims
from rgg_ros.diffusion.inference_mode import resolve_inference_mode, set_inference_mode
from rgg_ros.domains.base import GOAL, INVALID_INPUT, START, Domain, PlanningInputError
from rgg_ros.guidance.attribution import attribution_map, per_transition
from rgg_ros.methods.registry import candidates_for
from rgg_ros.methods.selection import CandidateScores, Selection
from rgg_ros.planner_config import DEFAULT_INFERENCE, FALLBACK_GAP_THRESHOLD, PlannerConfig, SamplerConfig

# A normalized start beyond this magnitude is refused unless the domain sets its own bound: the
# data's range maps to [-1, 1], and a state two ranges past either edge is no state the model has
# seen (1e30 velocities gave NaN plans).
MAX_NORMALIZED_INPUT = 3.0

__all__ = ["Plan", "Planner", "PlanningInputError", "SamplerConfig"]


@dataclass
class Plan:
    """One plan in world units. Knot h is the state planned for simulator step ``h * stride``."""

    states: np.ndarray            # (K, O) planned observations
    waypoints: np.ndarray         # (steps + 1, O) per-step states the controller follows
    actions: np.ndarray           # (steps, A) actions to execute (the planned ones where the model plans them)
    stride: int
    method: str = "diffuser"
    predicted_gap: float | None = None      # G(tau^0, 0) of the gap predictor, when one is loaded
    value: float | None = None              # J(tau^0, 0) of the value function, when one is loaded
    measured_gap: float | None = None       # the restoration gap itself, where the method measures it
    attribution: np.ndarray | None = None   # (K - 1,) one value per transition, when available
    infeasible: np.ndarray | None = None    # (K - 1,) transitions the domain's check rejects
    timings: dict = field(default_factory=dict)  # milliseconds
    candidates: np.ndarray | None = None    # (N, K, C) all samples, when asked for
    clipped_actions: int = 0                # action values outside the domain's bounds, clipped to them
    action_excess: float = 0.0              # how far outside the farthest of them was

    @property
    def is_artifact(self) -> bool:
        return bool(self.infeasible is not None and self.infeasible.any())

    @property
    def gap(self) -> float | None:
        """The gap that rejection compares with b: the gap predictor's, whose scale b is calibrated
        on, else the measured one (then b must be set for the measured gap's units)."""
        return self.predicted_gap if self.predicted_gap is not None else self.measured_gap

    @property
    def is_finite(self) -> bool:
        return bool(np.all(np.isfinite(self.states)) and np.all(np.isfinite(self.waypoints)))


class Planner:
    """A Diffuser bundle bound to its domain and a method. Whenever a gap predictor is loaded,
    every plan carries its predicted gap and attribution map, whatever the method."""

    def __init__(self, model_config, diffusion, normalizer, domain: Domain, config: PlannerConfig,
                 selection: Selection, bundle_id: str = "", gap_predictor=None, gap_bundle_id: str | None = None,
                 value_function=None, value_bundle_id: str | None = None, inference: str = DEFAULT_INFERENCE,
                 device: str | torch.device | None = None):
        """``inference``: how the networks run, "auto", "fast" or "eager"
        (``rgg_ros.diffusion.inference_mode``; eager on any device but the CPU). ``device``: where
        they run (``rgg_ros.device.resolve_device``; default CPU); the networks are moved there."""
        self.device = resolve_device(device)
        self.config = model_config        # the bundle's DiffuserConfig (env, knots, stride, ...)
        self.planner_config = config      # how plans are drawn and chosen
        self.diffusion = diffusion.eval().requires_grad_(False)
        self.normalizer = normalizer      # over the planned transition: actions, then observations
        # conditions hold observations only
        self.observation_normalizer = trailing_dims(normalizer, model_config.action_dim)
        self.domain = domain
        self.selection = selection
        self.bundle_id = bundle_id
        self.gap_predictor = gap_predictor
        self.gap_bundle_id = gap_bundle_id
        self.value_function = value_function
        self.value_bundle_id = value_bundle_id
        # rgg_ros.planner_memory.MemoryBudget: each plan's batch is estimated before it is drawn
        # (set by make_planner; None: no limit)
        self.memory_budget = None
        # "fast" or "eager"; eager off the CPU (traces and small-batch kernels are CPU measures)
        self.inference = resolve_inference_mode(inference, domain.closed_loop, self.device)
        for network in (self.diffusion, gap_predictor, value_function):
            if isinstance(network, torch.nn.Module):
                network.to(self.device)   # in place: guides and selections holding it see it moved
            set_inference_mode(network, self.inference)

    # ------------------------------------------------------------------ convenience views
    @property
    def method(self) -> str:
        return self.planner_config.method

    @property
    def sampler(self):
        return self.planner_config.sampler

    @property
    def guidance(self):
        return self.planner_config.guidance

    @property
    def guide(self):
        return self.selection.guide

    @property
    def n_samples(self) -> int:
        return candidates_for(self.method, self.planner_config.selection.n_samples)

    @property
    def gap_threshold(self) -> float:
        """b: the configured one, else the gap bundle's calibrated one, else the fallback."""
        b = self.planner_config.selection.gap_threshold
        return b or getattr(self.gap_predictor, "calibrated_threshold", None) or FALLBACK_GAP_THRESHOLD

    # ------------------------------------------------------------------ input checks
    def check_start(self, start) -> np.ndarray:
        return self._in_range("start", self.domain.check_start(start))

    def check_goal(self, goal) -> np.ndarray | None:
        g = self.domain.check_goal(goal)
        if g is None or GOAL not in self.domain.condition_knots(self.config.knots):
            return g     # a goal that is not a state (a stacking order) is the domain's to check
        return self._in_range("goal", g)

    def _in_range(self, what: str, state: np.ndarray) -> np.ndarray:
        """Refuse what the model cannot condition on: values far beyond the data's range, which
        would also overflow float32 on the way in."""
        with np.errstate(over="ignore", invalid="ignore"):
            z = self.observation_normalizer.normalize(state.astype(np.float32)[None])[0]
        bad = ~np.isfinite(z) | (np.abs(z) > getattr(self.domain, "max_normalized_input", MAX_NORMALIZED_INPUT))
        if bad.any():
            labels = self.domain.layout.observations
            i = int(np.argmax(bad))
            raise PlanningInputError(f"{what} {labels[i] if i < len(labels) else i}={state[i]:.6g} is far outside "
                                     f"the range of the model's data", INVALID_INPUT)
        return state

    # ------------------------------------------------------------------ planning
    def conditions(self, starts: np.ndarray, goals: np.ndarray | None = None) -> dict[int, torch.Tensor]:
        """The sampler's inpainting conditions: each named condition at the domain's knot."""
        values = {START: starts, GOAL: goals}
        cond = {}
        for name, knot in self.domain.condition_knots(self.config.knots).items():
            if values[name] is None:
                raise PlanningInputError(f"{self.domain.env} plans need a {name}", INVALID_INPUT)
            z = self.observation_normalizer.normalize(values[name].astype(np.float32))
            cond[knot] = torch.from_numpy(z).to(self.device)
        return cond

    def sample_normalized(self, cond, batch_size: int, generator: torch.Generator, guide=None):
        """Run the configured sampler; returns normalized plans (B, K, C) and the guide's values."""
        return self.diffusion.sample(cond, batch_size, sampler=self.sampler.sampler, n_steps=self.sampler.steps,
                                     generator=generator, guide=guide, return_values=True)

    def plan_batch(self, starts, goals=None, seed: int = 0, n_samples: int | None = None,
                   keep_candidates: bool = False) -> list[Plan]:
        """One plan per (start, goal) pair (per start in a domain without goals), chosen among
        ``n_samples`` candidates each (default: the configured count, else the method's)."""
        t0 = time.perf_counter()
        n_samples = n_samples or self.n_samples
        starts = np.stack([self.check_start(s) for s in np.atleast_2d(starts)])
        if goals is not None or self.domain.has_goal:
            goals = np.stack([self.check_goal(g) for g in np.atleast_2d(goals)])
            if len(starts) != len(goals):
                raise PlanningInputError(f"{len(starts)} starts but {len(goals)} goals")
        n = len(starts)
        if self.memory_budget is not None:
            try:
                self.memory_budget.check(n * n_samples)
            except ValueError as e:    # MemoryLimitError: refused before anything is allocated
                raise PlanningInputError(str(e), INVALID_INPUT) from None
        if goals is not None and hasattr(self.value_function, "bind_goals"):
            self.value_function.bind_goals(np.repeat(goals, n_samples, 0))   # J depends on each plan's goal
        cond = self.conditions(np.repeat(starts, n_samples, 0),
                               None if goals is None else np.repeat(goals, n_samples, 0))
        gen = torch.Generator().manual_seed(int(seed))   # on the CPU, whatever the device: same seed, same noise
        t1 = time.perf_counter()
        x, _ = self.sample_normalized(cond, n * n_samples, gen, guide=self.guide)
        t2 = time.perf_counter()
        gaps = self.predict_gaps(x) if self.selection.reads_gaps else None
        values = self.value_candidates(x)
        badness = self.selection.badness(x, n_samples, CandidateScores(predicted_gaps=gaps, values=values))
        kept = [0 if badness is None else int(np.argmin(np.nan_to_num(badness[i * n_samples:(i + 1) * n_samples],
                                                                       nan=np.inf))) for i in range(n)]
        # only the kept plans are served with an attribution: computing it for every candidate
        # would cost a backward pass through G per candidate for nothing
        rows_kept = [i * n_samples + k for i, k in enumerate(kept)]
        kept_gaps, attributions = self.score_candidates(x[rows_kept])
        world = self.normalizer.unnormalize(x.cpu().numpy()).reshape(n, n_samples, self.config.knots, -1)
        world = world.astype(np.float64)
        plans = []
        for i, k in enumerate(kept):
            rows = slice(i * n_samples, (i + 1) * n_samples)
            plan = self._make_plan(world[i, k], world[i] if keep_candidates else None)
            if kept_gaps is not None:
                plan.predicted_gap = float(kept_gaps[i])
                plan.attribution = attributions[i]
            if values is not None:
                plan.value = float(values[rows][k])
            if self.selection.measured and badness is not None:
                plan.measured_gap = float(badness[rows][k])
            plans.append(plan)
        t3 = time.perf_counter()
        for p in plans:
            p.timings = {"total_ms": 1e3 * (t3 - t0), "sample_ms": 1e3 * (t2 - t1),
                         "per_plan_ms": 1e3 * (t3 - t0) / n, "batch": n, "n_samples": n_samples}
        return plans

    def plan(self, start, goal=None, seed: int = 0, n_samples: int | None = None, keep_candidates: bool = False) -> Plan:
        goals = None if goal is None else np.asarray(goal)[None]
        return self.plan_batch(np.asarray(start)[None], goals, seed, n_samples, keep_candidates)[0]

    def value_candidates(self, x: torch.Tensor) -> np.ndarray | None:
        """J(tau^0, 0) (N,) of the value function, if one is loaded; None otherwise."""
        return _at_clean_plans(self.value_function, x)

    def predict_gaps(self, x: torch.Tensor) -> np.ndarray | None:
        """G(tau^0, 0) (N,) of every candidate, if a gap predictor is loaded; None otherwise."""
        return _at_clean_plans(self.gap_predictor, x)

    def score_candidates(self, x: torch.Tensor):
        """Predicted gaps G(tau^0, 0) (N,) and per-transition attributions (N, K-1), if a gap
        predictor is loaded; (None, None) otherwise."""
        if self.gap_predictor is None:
            return None, None
        t0 = torch.zeros(len(x), dtype=torch.long, device=x.device)
        with torch.enable_grad():
            xg = x.detach().requires_grad_(True)
            m, gaps = attribution_map(self.gap_predictor, xg, t0, self.guidance.attribution)
        return (gaps.detach().cpu().numpy().astype(np.float64),
                per_transition(m.detach()).cpu().numpy().astype(np.float64))

    def _make_plan(self, trajectory, candidates) -> Plan:
        """A Plan from one sampled (K, A + O) trajectory: actions first, as Diffuser lays them out."""
        a = self.config.action_dim
        states, actions = trajectory[:, a:], (trajectory[:, :a] if a else None)
        execution = self.domain.execution(states, self.config.stride, actions)
        held = clip_to_bounds(execution.actions, self.domain.action_bounds())
        # the check judges what the model planned; what is published and executed is held in bounds
        return Plan(states=states, waypoints=execution.waypoints, actions=held.actions if held else None,
                    stride=self.config.stride, method=self.method,
                    infeasible=self.domain.check_plan(states, actions), candidates=candidates,
                    clipped_actions=held.clipped if held else 0, action_excess=held.excess if held else 0.0)


def _at_clean_plans(net, x: torch.Tensor) -> np.ndarray | None:
    """net(x, t = 0) per plan as float64, or None without a net."""
    if net is None:
        return None
    with torch.no_grad():
        return net(x, torch.zeros(len(x), dtype=torch.long, device=x.device)).cpu().numpy().astype(np.float64)
