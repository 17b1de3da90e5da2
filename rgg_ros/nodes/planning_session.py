"""What the planner node does with one request, without ROS: check it, plan it, judge the result.

A request carries a goal and either a start (GetPlan) or none (a goal on ``goal_pose``: the
start is the newest odometry, waited for until it is at least as new as the goal; without
odometry, or with ``start_from_tf``, the robot's pose on TF). Starts and goals in another frame
are transformed into the planner's through TF (``frames``); a goal inside a wall or off the map
moves to the nearest free goal within the tolerance (the call's, else the node's). In a domain
without goals (locomotion, closed loop) every received state is a request of its own: a start
and no goal. Any input
the planner cannot use ends as an outcome with an error and no plan, never as an exception.
``assess`` turns an outcome into a diagnostics level, message and values.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np

from rgg_ros.diffusion.cancellation import PlanningCancelled
from rgg_ros.methods.registry import candidates_for
from rgg_ros.domains.receding_horizon import step_seed
from rgg_ros.planner_config import PlannerConfig
from rgg_ros.interface.topics import MAX_ECHO_CHARS, RESULT_NAMES, PlanKeys, PlanResultCode, clip, result_code
from rgg_ros.nodes.frames import in_planning_frame, pose_from_tf
from rgg_ros.nodes.latest_state import LatestState
from rgg_ros.planner import Plan, Planner, PlanningInputError
from rgg_ros.rejection import plan_with_rejection
from rgg_ros.interface.tf_buffer import NS_PER_S, TransformBuffer, TransformError

# How long a goal waits for odometry at least as new as itself: the simulator publishes the
# episode's first state and its goal together, and DDS may deliver them in either order.
FRESH_STATE_TIMEOUT_S = 1.0
# Without any state yet, how often a goal looks for a TF pose while it waits for odometry
TF_POLL_S = 0.01
GAP_DECIMALS = 4
MAX_REASON_CHARS = 4 * MAX_ECHO_CHARS   # a reason quotes a few clipped inputs


@dataclass(frozen=True)
class RuntimeSettings:
    """Parameters read for every plan (they may change while the node is active)."""

    frame_id: str = "map"            # the frame plans are made in (the node's global_frame)
    robot_base_frame: str = "base_link"   # the robot's frame on TF: its pose is the start without odometry
    transform_tolerance_s: float = 0.1    # how far a TF lookup may reach past the transforms' times
    tolerance: float = 0.0           # meters a goal in a wall or off the map may move to a free one
    start_from_tf: bool = False      # the start is always the TF pose (odometry gives only its velocity)
    seed: int = 0
    n_samples: int = 0           # 0: the method's default
    gap_threshold: float = PlannerConfig().selection.gap_threshold
    max_replans: int = PlannerConfig().selection.max_replans
    on_rejection: str = PlannerConfig().selection.on_rejection
    max_state_age_s: float = 0.0     # 0: a start state from a topic may be of any age
    on_stale_start: str = "refuse"   # older than max_state_age_s: "refuse" (STALE_START) or "warn"


@dataclass(frozen=True)
class PlanRequest:
    source: str                       # "goal_pose" or "get_plan"
    goal: np.ndarray | None           # (x, y) as received (checked by the planner); None: a goal-less request
    goal_frame: str
    goal_stamp_ns: int
    received_s: float                 # time.perf_counter() at receipt
    start: np.ndarray | None = None   # None: the newest odometry / observation
    start_frame: str = ""
    start_stamp_ns: int = 0
    plan_id: int = 0
    start_names: tuple[str, ...] | None = None   # the names a labelled start gives its values
    step: int | None = None           # closed loop: the state's control step (seeded as rgg eval seeds it)
    start_from_topic: bool = False    # the given start is a state received on a topic (its age is checked)
    tolerance: float = 0.0            # GetPlan's tolerance (meters); 0: the node's ``tolerance``
    received_stamp_ns: int = 0        # the node's clock at receipt, unique per request (0: not kept)


@dataclass
class PlanOutcome:
    request: PlanRequest
    settings: RuntimeSettings
    plan: Plan | None = None
    error: str | None = None
    code: int = PlanResultCode.NONE
    request_ms: float = 0.0           # receipt to result, queueing included
    attempts: int = 0                 # plans drawn (more than one: rejection replanned)
    warnings: list[str] = field(default_factory=list)   # served, but the caller should know
    start_age_s: float | None = None  # age of a start state read from a topic
    received: PlanRequest | None = None   # the request as it came, before TF and tolerance moved its goal
    goal_moved_m: float = 0.0         # how far the goal was moved to the nearest free goal (tolerance)
    goal_tolerance: float = 0.0       # the tolerance the goal was judged with

    @property
    def response_stamp_ns(self) -> int:
        """The header stamp of the Path a caller gets: its plan's (the start's stamp), or, with no
        plan, the request's receipt stamp, unique per request (0: the caller's clock decides)."""
        if self.ok and self.stamp_ns:
            return self.stamp_ns
        return self.request.received_stamp_ns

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
        # Candidates per plan when the n_samples parameter is 0: the domain's default (Maze2D: 0,
        # the method's own), as rgg eval draws them.
        self.default_samples = planner.domain.planner_defaults().selection.n_samples
        self.plan_steps = max(1, int(getattr(planner.domain, "plan_steps", 1)))

    @property
    def closed_loop(self) -> bool:
        """Plans are made from every received state, without a goal (locomotion)."""
        return bool(self.planner.domain.closed_loop)

    def samples(self, settings: RuntimeSettings) -> int:
        return candidates_for(self.method, settings.n_samples or self.default_samples)

    def solve(self, request: PlanRequest, settings: RuntimeSettings, states: LatestState | None = None,
              now_ns: int | None = None, tf: TransformBuffer | None = None) -> PlanOutcome:
        """``now_ns``: the clock the start states are stamped with (for their age); ``tf``: the
        transforms that bring starts and goals of other frames into the planner's."""
        outcome = PlanOutcome(request, settings, received=request)
        try:
            if request.goal is not None:   # before waiting for a start state
                request = replace(request, goal=self._in_frame("goal", request.goal, request.goal_frame,
                                                               request.goal_stamp_ns, settings, tf),
                                  goal_frame=settings.frame_id)
                request = self._within_tolerance(outcome, request, settings)
                outcome.request = request
            self._check_names(request.start_names)
            from_topic = request.start is None or request.start_from_topic
            request = self._with_start(request, states, settings, tf)
            request = replace(request, start=self._in_frame("start", request.start, request.start_frame,
                                                            request.start_stamp_ns, settings, tf),
                              start_frame=settings.frame_id)
            outcome.request = request
            if from_topic and now_ns is not None:
                self._check_age(outcome, settings, now_ns)
            outcome.plan = self._plan(outcome, settings)
        except PlanningCancelled:
            raise               # the worker answers a cancelled request (INACTIVE), not as a failure
        except PlanningInputError as e:
            outcome.error, outcome.code = clip(e, MAX_REASON_CHARS), result_code(getattr(e, "code", "INVALID_INPUT"))
        except Exception as e:  # a planner failure must not take the node down: report it instead
            outcome.error, outcome.code = clip(f"planner failed: {type(e).__name__}: {e}", MAX_REASON_CHARS), PlanResultCode.UNKNOWN
        outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)
        return outcome

    def _within_tolerance(self, outcome: PlanOutcome, request: PlanRequest, settings: RuntimeSettings) -> PlanRequest:
        """The request with the goal the domain plans for it: the goal given, or, for one inside a
        wall or off the map, the nearest free goal within the tolerance (the call's, else the
        node's); PlanningInputError naming the distance beyond it."""
        tolerance = float(request.tolerance) or settings.tolerance
        if not math.isfinite(tolerance) or tolerance < 0:
            raise PlanningInputError(f"tolerance must be a finite number of meters >= 0, got {tolerance}",
                                     "INVALID_INPUT")
        moved = self.planner.domain.goal_within_tolerance(request.goal, tolerance)
        outcome.goal_moved_m, outcome.goal_tolerance = moved.moved_m, tolerance
        return replace(request, goal=moved.goal) if moved.moved_m else request

    def _plan(self, outcome: PlanOutcome, settings: RuntimeSettings) -> Plan:
        request, b = outcome.request, self.gap_threshold(settings)
        result = plan_with_rejection(
            lambda seed: self.planner.plan(request.start, request.goal, seed=seed, n_samples=self.samples(settings)),
            self.plan_seed(request, settings), b, settings.max_replans)
        plan, outcome.attempts = result.plan, result.attempts
        if not plan.is_finite:
            raise PlanningInputError("the planner returned a plan with NaN or inf", "NO_VALID_PATH")
        if settings.max_replans and not result.accepted:
            gap = "unknown" if plan.gap is None else f"{plan.gap:.3f}"
            what = f"no plan with a gap <= threshold {b:g} in {result.attempts} attempts (best {gap})"
            if settings.on_rejection == "refuse":
                raise PlanningInputError(what, "NO_VALID_PATH")
            outcome.warnings.append(f"{what}: serving the best")
        return plan

    def _check_names(self, names: tuple[str, ...] | None) -> None:
        expected = tuple(self.planner.domain.layout.observations)
        if names is not None and tuple(names) != expected:
            raise PlanningInputError(f"{names_difference(tuple(names), expected)}: the state names its values "
                                     f"{clip(', '.join(names))}; {self.planner.domain.env} expects "
                                     f"{', '.join(expected)}", "INVALID_INPUT")

    def _check_age(self, outcome: PlanOutcome, settings: RuntimeSettings, now_ns: int) -> None:
        age = (now_ns - outcome.request.start_stamp_ns) / 1e9
        outcome.start_age_s = age
        if settings.max_state_age_s and age > settings.max_state_age_s:
            what = f"the newest start state is {age:.3f} s old (max_state_age_s {settings.max_state_age_s:g})"
            if settings.on_stale_start == "refuse":
                raise PlanningInputError(what, "STALE_START")
            outcome.warnings.append(what)

    def _in_frame(self, what: str, values, frame: str, stamp_ns: int, settings: RuntimeSettings,
                  tf: TransformBuffer | None):
        """``values`` in the planner's frame; a closed-loop state is in it by construction."""
        if self.closed_loop:
            return values
        return in_planning_frame(what, values, frame, stamp_ns, settings.frame_id, settings.transform_tolerance_s, tf)

    def _with_start(self, request: PlanRequest, states: LatestState | None, settings: RuntimeSettings,
                    tf: TransformBuffer | None) -> PlanRequest:
        """The request with its start: the one given, the newest state, or the TF pose (when
        ``start_from_tf``, or when TF is read and no state has come at all)."""
        if request.start is not None:
            return request
        if not self.closed_loop and settings.start_from_tf:
            return self._start_from_tf(request, states, settings, tf, self.fresh_state_timeout_s)
        if not self.closed_loop and tf is not None and (states is None or states.latest() is None):
            return self._first_of_state_or_tf(request, states, settings, tf)
        latest = states.wait_newer(request.goal_stamp_ns, self.fresh_state_timeout_s) if states else None
        if latest is None:
            raise PlanningInputError("no start state: nothing received on 'odom' or 'observation' yet", "NO_START")
        return _from_state(request, latest)

    def _first_of_state_or_tf(self, request: PlanRequest, states: LatestState | None, settings: RuntimeSettings,
                              tf: TransformBuffer) -> PlanRequest:
        """No state yet: the first of a state or a TF pose at least as new as the goal (a robot's
        first odometry may come just after its goal); at the timeout, an older state, else the
        TF pose, else a TF_ERROR naming the transform."""
        deadline = time.monotonic() + self.fresh_state_timeout_s
        while True:
            remaining = deadline - time.monotonic()
            latest = states.wait_newer(request.goal_stamp_ns, max(0.0, min(TF_POLL_S, remaining))) if states else None
            if latest is not None and (latest.stamp_ns >= request.goal_stamp_ns or remaining <= 0):
                return _from_state(request, latest)
            try:
                found = tf.lookup(settings.frame_id, settings.robot_base_frame)
            except TransformError:
                found = None
            if found is not None and (found.stamp_ns == 0 or found.stamp_ns >= request.goal_stamp_ns):
                return self._start_from_tf(request, states, settings, tf, 0.0)
            if remaining <= 0:
                return self._start_from_tf(request, states, settings, tf, 0.0)

    def _start_from_tf(self, request: PlanRequest, states: LatestState | None, settings: RuntimeSettings,
                       tf: TransformBuffer | None, timeout_s: float) -> PlanRequest:
        """The start at the ``frame_id`` -> ``robot_base_frame`` transform, waited for (at most
        ``timeout_s``) until it is as new as the goal; its velocity the newest odometry's (zero
        without one)."""
        if tf is None:
            raise PlanningInputError("start_from_tf: no TF is read (tf2_msgs is not importable)", "TF_ERROR")
        xy, stamp = pose_from_tf(tf, settings.frame_id, settings.robot_base_frame, request.goal_stamp_ns, timeout_s)
        velocity = _state_velocity(states.latest() if states else None, settings, tf)
        return replace(request, start=np.concatenate([xy, velocity]), start_frame=settings.frame_id,
                       start_stamp_ns=stamp or request.goal_stamp_ns)

    def plan_seed(self, request: PlanRequest, settings: RuntimeSettings) -> int:
        """The seed a request is planned with. A state labelled with its step: rgg eval's seed of
        that step (a plan per control step in locomotion, per plan of ``plan_steps`` control steps
        in stacking). A closed-loop state without one (``joint_states``, an unlabelled
        observation): the seed of its stamp, so every control step draws fresh noise, as the
        evaluation's steps do, and a replayed state draws the same. A goal: ``seed`` itself."""
        if request.step is not None:
            return step_seed(settings.seed, request.step // self.plan_steps)
        if self.closed_loop and request.start_stamp_ns:
            return step_seed(settings.seed, request.start_stamp_ns)
        return settings.seed

    def gap_threshold(self, settings: RuntimeSettings) -> float:
        """b: the parameter when set (> 0), else the planner's (its gap bundle's calibrated b, else the fallback)."""
        return settings.gap_threshold or self.planner.gap_threshold

    def assess(self, outcome: PlanOutcome) -> Assessment:
        """The outcome's diagnostics level, message and values (a moved goal said in both)."""
        a = self._assess(outcome)
        if not outcome.goal_moved_m or not outcome.ok:
            return a
        moved = (f"goal moved {outcome.goal_moved_m:.3f} m to the nearest free goal {a.values[PlanKeys.GOAL]} "
                 f"(tolerance {outcome.goal_tolerance:g})")
        values = a.values | {PlanKeys.GOAL_MOVED_M: f"{outcome.goal_moved_m:.4f}",
                             PlanKeys.TOLERANCE: f"{outcome.goal_tolerance:g}"}
        return Assessment(a.level, f"{a.message}; {moved}", values)

    def _assess(self, outcome: PlanOutcome) -> Assessment:
        settings, request = outcome.settings, outcome.request
        b = self.gap_threshold(settings)
        values = {PlanKeys.METHOD: self.method, PlanKeys.BUNDLE: self.bundle,
                  PlanKeys.BUNDLE_HASH: self.planner.bundle_id,
                  **request_identity(outcome.received or request, outcome.response_stamp_ns),
                  **({PlanKeys.GOAL: _fmt(request.goal)} if request.goal is not None else {}),
                  **({PlanKeys.START_STAMP: request.start_stamp_ns} if request.goal is None or self.closed_loop
                     else {}),
                  PlanKeys.GOAL_STAMP: request.goal_stamp_ns, **result_values(outcome.code)}
        if request.start is not None:
            values[PlanKeys.START] = _fmt(request.start)
        if outcome.start_age_s is not None:
            values[PlanKeys.START_AGE_S] = f"{outcome.start_age_s:.3f}"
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
            PlanKeys.ATTEMPTS: outcome.attempts,
            PlanKeys.MAP_WALL_CROSSINGS: int(np.sum(plan.infeasible)) if plan.infeasible is not None else unavailable,
        }
        values[PlanKeys.CLIPPED_ACTIONS] = plan.clipped_actions
        clipped = (f"{plan.clipped_actions} planned action values outside the action bounds clipped to them "
                   f"(by up to {plan.action_excess:.3g})" if plan.clipped_actions else "")
        warning = "; ".join(w for w in (*outcome.warnings, clipped) if w)
        gap = plan.predicted_gap
        if gap is None:
            values[PlanKeys.PREDICTED_GAP] = unavailable
            values[PlanKeys.ARTIFACT_FLAG] = unavailable
            if warning:
                return Assessment("WARN", f"plan ready; {warning}", values)
            return Assessment("OK", f"plan ready; restoration gap {unavailable}", values)
        flagged = not gap <= b           # a NaN gap is never below the threshold
        values[PlanKeys.PREDICTED_GAP] = f"{gap:.{GAP_DECIMALS}f}"
        values[PlanKeys.ARTIFACT_FLAG] = str(flagged).lower()
        if flagged or warning:
            why = f"predicted restoration gap {gap:.3f} > threshold {b:g}: the plan may be infeasible" if flagged else ""
            return Assessment("WARN", "; ".join(w for w in (why, warning) if w), values)
        return Assessment("OK", f"plan ready; predicted restoration gap {gap:.3f} <= threshold "
                                f"{b:g}", values)


class ReceiptStamps:
    """Receipt stamps, one per request, strictly increasing: two requests received within one
    tick of the clock (a simulated clock stands still while the simulator waits) get stamps 1 ns
    apart, so each one's answer can be told apart by its stamp."""

    def __init__(self):
        self._last = 0
        self._lock = threading.Lock()

    def next(self, now_ns: int) -> int:
        """A stamp at ``now_ns``, or 1 ns after the previous one if that is not earlier."""
        with self._lock:
            self._last = max(int(now_ns), self._last + 1)
            return self._last


def names_difference(names: tuple[str, ...], expected: tuple[str, ...]) -> str:
    """What differs first between a state's value names and the domain's, in a few words."""
    missing = [n for n in expected if n not in names]
    extra = [n for n in names if n not in expected]
    head = f"{len(names)} values named, {len(expected)} expected"
    if missing or extra:
        parts = ([f"missing {clip(', '.join(missing[:4]) + (', ...' if len(missing) > 4 else ''))}"] if missing else []) + \
                ([f"unknown {clip(', '.join(extra[:4]) + (', ...' if len(extra) > 4 else ''))}"] if extra else [])
        return f"{head}; {'; '.join(parts)}" if len(names) != len(expected) else "; ".join(parts)
    if len(names) != len(expected):
        return head + " (a name repeated)"
    i = next(i for i, (a, b) in enumerate(zip(names, expected)) if a != b)
    return f"the names are in another order (value {i} is {clip(repr(names[i]))}, expected {expected[i]!r})"


def request_identity(request, response_stamp_ns: int = 0) -> dict:
    """What a caller matches a result by: where it came from, its plan id, the goal as it was
    sent (pose and frame) with its stamp, and the stamp of the Path it was answered with."""
    first = getattr(request, "first", request)   # a request through poses: its first leg
    values = {PlanKeys.SOURCE: request.source, PlanKeys.PLAN_ID: request.plan_id,
              PlanKeys.GOAL_STAMP: request.goal_stamp_ns}
    if getattr(first, "goal", None) is not None:
        values[PlanKeys.REQUESTED_GOAL] = _fmt(first.goal)
        values[PlanKeys.GOAL_FRAME] = clip(first.goal_frame)
    if response_stamp_ns:
        values[PlanKeys.RESPONSE_STAMP] = int(response_stamp_ns)
    return values


def unplanned_values(request, code: int, reason: str) -> dict:
    """The result values of a request that was never planned (busy, inactive, timed out)."""
    values = {**request_identity(request, getattr(request, "received_stamp_ns", 0)), PlanKeys.REASON: reason,
              **result_values(code)}
    if getattr(request, "start_stamp_ns", None):   # a state refused before planning: named as planned ones are
        values[PlanKeys.START_STAMP] = request.start_stamp_ns
    return values


def result_values(code: int) -> dict:
    return {PlanKeys.CODE: int(code), PlanKeys.RESULT: RESULT_NAMES.get(int(code), "UNKNOWN")}


def _from_state(request: PlanRequest, latest) -> PlanRequest:
    """The request starting at a received state (in the frame it came in)."""
    return replace(request, start=latest.state, start_frame=latest.frame_id, start_stamp_ns=latest.stamp_ns)


def _state_velocity(latest, settings: RuntimeSettings, tf: TransformBuffer) -> np.ndarray:
    """The newest state's (vx, vy) turned into the planner's frame; zero without a state that
    has one, or where TF cannot turn it (the TF pose is the start still: a robot at rest)."""
    if latest is None or np.asarray(latest.state).size < 4:
        return np.zeros(2)
    v = np.asarray(latest.state[2:4], dtype=np.float64)
    if latest.frame_id == settings.frame_id:
        return v
    try:
        found = tf.lookup(settings.frame_id, latest.frame_id, latest.stamp_ns,
                          round(settings.transform_tolerance_s * NS_PER_S))
    except TransformError:
        return np.zeros(2)
    return found.transform.apply_vector(v)


def _fmt(values) -> str:
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    return "[" + ", ".join("nan" if math.isnan(x) else f"{x:.4f}" for x in v) + "]"
