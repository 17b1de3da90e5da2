"""What the planner node does with one request, without ROS: check it, plan it, judge the result.

A request carries a goal and either a start (GetPlan) or none (a goal on ``goal_pose``: the
start is the newest odometry, waited for until it is at least as new as the goal). Any input
the planner cannot use ends as an outcome with an error and no plan, never as an exception.
``assess`` turns an outcome into a diagnostics level, message and values.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from rgg_ros.methods.registry import candidates_for
from rgg_ros.planner_config import FALLBACK_GAP_THRESHOLD, PlannerConfig
from rgg_ros.interface.topics import PlanKeys
from rgg_ros.nodes.latest_state import LatestState
from rgg_ros.planner import Plan, Planner, PlanningInputError

# How long a goal waits for odometry at least as new as itself: the simulator publishes the
# episode's first state and its goal together, and DDS may deliver them in either order.
FRESH_STATE_TIMEOUT_S = 1.0
GAP_DECIMALS = 4


@dataclass(frozen=True)
class RuntimeSettings:
    """Parameters read for every plan (they may change while the node is active)."""

    frame_id: str = "map"
    seed: int = 0
    n_samples: int = 0           # 0: the method's default
    gap_threshold: float = PlannerConfig().selection.gap_threshold


@dataclass(frozen=True)
class PlanRequest:
    source: str                       # "goal_pose" or "get_plan"
    goal: np.ndarray                  # (x, y) as received (checked by the planner)
    goal_frame: str
    goal_stamp_ns: int
    received_s: float                 # time.perf_counter() at receipt
    start: np.ndarray | None = None   # None: the newest odometry / observation
    start_frame: str = ""
    start_stamp_ns: int = 0
    plan_id: int = 0


@dataclass
class PlanOutcome:
    request: PlanRequest
    settings: RuntimeSettings
    plan: Plan | None = None
    error: str | None = None
    request_ms: float = 0.0           # receipt to result, queueing included

    @property
    def ok(self) -> bool:
        return self.plan is not None

    @property
    def stamp_ns(self) -> int:
        """Time of the plan's first pose: the start state's stamp."""
        return self.request.start_stamp_ns


@dataclass(frozen=True)
class Assessment:
    level: str                        # OK / WARN / ERROR
    message: str
    values: dict


class PlanningSession:
    """A configured planner (bundle, method, guidance parameters) answering requests."""

    def __init__(self, planner: Planner, bundle: str, fresh_state_timeout_s: float = FRESH_STATE_TIMEOUT_S):
        self.planner = planner
        self.bundle = str(bundle)
        self.method = planner.method
        self.fresh_state_timeout_s = fresh_state_timeout_s

    def samples(self, settings: RuntimeSettings) -> int:
        return candidates_for(self.method, settings.n_samples)

    def solve(self, request: PlanRequest, settings: RuntimeSettings,
              states: LatestState | None = None) -> PlanOutcome:
        outcome = PlanOutcome(request, settings)
        try:
            _check_frame("goal", request.goal_frame, settings.frame_id)   # before waiting for a start state
            request = self._with_start(request, states)
            outcome.request = request
            _check_frame("start", request.start_frame, settings.frame_id)
            outcome.plan = self.planner.plan(request.start, request.goal, seed=settings.seed,
                                             n_samples=self.samples(settings))
        except PlanningInputError as e:
            outcome.error = str(e)
        except Exception as e:  # a planner failure must not take the node down: report it instead
            outcome.error = f"planner failed: {type(e).__name__}: {e}"
        outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)
        return outcome

    def _with_start(self, request: PlanRequest, states: LatestState | None) -> PlanRequest:
        if request.start is not None:
            return request
        latest = states.wait_newer(request.goal_stamp_ns, self.fresh_state_timeout_s) if states else None
        if latest is None:
            raise PlanningInputError("no start state: nothing received on 'odom' or 'observation' yet")
        return replace(request, start=latest.state, start_frame=latest.frame_id, start_stamp_ns=latest.stamp_ns)

    def gap_threshold(self, settings: RuntimeSettings) -> float:
        """b: the parameter when set (> 0), else the gap bundle's calibrated one, else a fallback."""
        return settings.gap_threshold or self.planner.gap_threshold or FALLBACK_GAP_THRESHOLD

    def assess(self, outcome: PlanOutcome) -> Assessment:
        settings, request = outcome.settings, outcome.request
        b = self.gap_threshold(settings)
        values = {PlanKeys.METHOD: self.method, PlanKeys.BUNDLE: self.bundle,
                  PlanKeys.BUNDLE_HASH: self.planner.bundle_id, PlanKeys.SOURCE: request.source,
                  PlanKeys.PLAN_ID: request.plan_id, PlanKeys.GOAL: _fmt(request.goal)}
        if request.start is not None:
            values[PlanKeys.START] = _fmt(request.start)
        if not outcome.ok:
            values[PlanKeys.REASON] = outcome.error
            values[PlanKeys.REQUEST_LATENCY_MS] = f"{outcome.request_ms:.2f}"
            return Assessment("ERROR", f"no plan: {outcome.error}", values)
        plan = outcome.plan
        sampler = self.planner.sampler
        unavailable = f"unavailable (method {plan.method})"
        values |= {
            PlanKeys.SAMPLER: sampler.sampler + (f"-{sampler.n_steps}" if sampler.n_steps else "-all"),
            PlanKeys.N_SAMPLES: self.samples(settings),
            PlanKeys.GAP_THRESHOLD: b,
            PlanKeys.ATTRIBUTION: self.planner.guidance.attribution if plan.attribution is not None else unavailable,
            PlanKeys.LATENCY_MS: f"{plan.timings.get('total_ms', float('nan')):.2f}",
            PlanKeys.REQUEST_LATENCY_MS: f"{outcome.request_ms:.2f}",
            PlanKeys.MAP_WALL_CROSSINGS: int(np.sum(plan.infeasible)) if plan.infeasible is not None else unavailable,
        }
        gap = plan.predicted_gap
        if gap is None:
            values[PlanKeys.PREDICTED_GAP] = unavailable
            values[PlanKeys.ARTIFACT_FLAG] = unavailable
            return Assessment("OK", f"plan ready; restoration gap {unavailable}", values)
        flagged = bool(gap > b)
        values[PlanKeys.PREDICTED_GAP] = f"{gap:.{GAP_DECIMALS}f}"
        values[PlanKeys.ARTIFACT_FLAG] = str(flagged).lower()
        if flagged:
            return Assessment("WARN", f"predicted restoration gap {gap:.3f} > threshold {b:g}: "
                                      f"the plan may be infeasible", values)
        return Assessment("OK", f"plan ready; predicted restoration gap {gap:.3f} <= threshold "
                                f"{b:g}", values)


def _check_frame(what: str, frame: str, expected: str) -> None:
    # No TF lookups here: a pose in another frame cannot be transformed, so it is refused.
    if frame != expected:
        raise PlanningInputError(f"{what} is in frame {frame!r}, the planner plans in {expected!r} "
                                 f"(no TF transform is applied)")


def _fmt(values) -> str:
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    return "[" + ", ".join("nan" if math.isnan(x) else f"{x:.4f}" for x in v) + "]"
