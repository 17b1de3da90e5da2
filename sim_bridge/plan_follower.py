"""Following a received plan in the simulator, and scoring the episode (numpy only: no torch, no ROS).

A plan arrives as timed points (a MultiDOFJointTrajectory or a nav_msgs/Path: positions one
simulator step apart, the first at the stamp of the state it was planned from). The follower
knows under which stamp it published each state of the episode, so it knows at which step the
plan starts: at step t it tracks the plan's waypoint for t - start_step with Diffuser's
controller (``diffuser_action`` on ``waypoint_at``), exactly as the paper's open-loop protocol
does for a plan made at step 0. The trajectory carries the planned velocities the controller
uses; a Path has none, so its velocities are the poses' finite differences over their stamps,
ending at rest (Diffuser's goal condition).
"""
from __future__ import annotations

import threading
from dataclasses import asdict, dataclass
from typing import Callable

import numpy as np

from rgg_ros.tasks.waypoint_tracking import diffuser_action, waypoint_at

NS_PER_S = 1_000_000_000
# A received plan may cover at most this many episodes' worth of steps: room for a planner whose
# horizon outlasts the episode, while a plan of millions of points (or one whose stamps span
# years, which resampling per step would turn into as many waypoints) is refused, not followed.
MAX_PLAN_EPISODES = 2


IGNORED = "ignored"   # how ``offer`` begins its answer for a plan it does not take


class InvalidPlan(ValueError):
    """A received plan the follower must not take (the message says why)."""


@dataclass(frozen=True)
class PlanLimits:
    """What a received plan must satisfy: its frame, at most ``max_points`` points spanning at most
    ``max_span_ns``."""

    frame_id: str
    max_points: int
    max_span_ns: int

    @classmethod
    def for_episode(cls, frame_id: str, episode_steps: int, dt: float) -> "PlanLimits":
        steps = MAX_PLAN_EPISODES * int(episode_steps)
        return cls(frame_id, steps + 1, int(round(steps * float(dt) * NS_PER_S)))


def check_plan(plan: "TimedPlan", limits: PlanLimits) -> None:
    """Raise InvalidPlan naming the first problem of a non-empty plan: too many points, values that
    are not finite, stamps that do not increase strictly or span more than the limit."""
    n = len(plan.xy)
    if n > limits.max_points:
        raise InvalidPlan(f"{n} points, more than {limits.max_points} ({MAX_PLAN_EPISODES} episodes of steps)")
    if plan.xy.shape != (n, 2) or (plan.velocities is not None and plan.velocities.shape != (n, 2)):
        raise InvalidPlan("positions and velocities must be one (x, y) pair per point")
    if not np.isfinite(plan.xy).all():
        raise InvalidPlan("a position is NaN or inf")
    if plan.velocities is not None and not np.isfinite(plan.velocities).all():
        raise InvalidPlan("a velocity is NaN or inf")
    times = np.asarray(plan.times_ns, dtype=np.int64)
    if times.shape != (n,):
        raise InvalidPlan("one stamp per point is required")
    if n > 1 and np.any(np.diff(times) <= 0):
        raise InvalidPlan("point stamps must increase strictly")
    if n and int(times[-1]) - int(times[0]) > limits.max_span_ns:
        raise InvalidPlan(f"points span {(int(times[-1]) - int(times[0])) / NS_PER_S:.6g} s, more than "
                          f"{limits.max_span_ns / NS_PER_S:g} s ({MAX_PLAN_EPISODES} episodes)")


@dataclass(frozen=True)
class TimedPlan:
    """A received plan: pose i at ``times_ns[i]``; ``start_stamp_ns`` names the state it starts from."""

    start_stamp_ns: int
    times_ns: np.ndarray       # (N,) int64, increasing
    xy: np.ndarray             # (N, 2)
    velocities: np.ndarray | None = None   # (N, 2) planned, when the message carries them

    @property
    def empty(self) -> bool:
        return len(self.xy) == 0


def waypoints_from_timed_poses(times_ns: np.ndarray, xy: np.ndarray, dt: float,
                               velocities: np.ndarray | None = None) -> np.ndarray:
    """(M, 4) per-step waypoints (x, y, vx, vy): the poses resampled every ``dt`` from the first;
    the planned velocities resampled likewise when given, else central differences of the
    positions with the last at rest."""
    t = (np.asarray(times_ns, dtype=np.int64) - int(times_ns[0])) / NS_PER_S
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(xy) == 1:
        return np.concatenate([xy, np.zeros((1, 2)) if velocities is None else velocities[:1]], axis=1)
    if np.any(np.diff(t) <= 0):
        raise ValueError("pose stamps must increase strictly")
    # Half a step of slack so that poses stamped exactly every dt map one to one onto steps.
    steps = np.arange(int(np.floor(t[-1] / dt + 0.5)) + 1) * dt
    pos = np.stack([np.interp(steps, t, xy[:, d]) for d in range(2)], axis=1)
    if velocities is not None:
        vel = np.stack([np.interp(steps, t, np.asarray(velocities, dtype=np.float64)[:, d]) for d in range(2)], axis=1)
    else:
        vel = np.gradient(pos, dt, axis=0) if len(pos) > 1 else np.zeros_like(pos)
        vel[-1] = 0.0
    return np.concatenate([pos, vel], axis=1)


class PlanFollower:
    """Which waypoint at which step. Thread-safe: plans are offered from a message callback while
    the simulator thread asks for actions."""

    def __init__(self, dt: float):
        self.dt = float(dt)
        self._lock = threading.Lock()
        self._step_of_stamp: dict[int, int] = {}
        self._waypoints: np.ndarray | None = None
        self._start_step = 0
        self._hold = np.zeros(4)
        self._last_state = np.zeros(4)
        self._decided = threading.Event()   # a plan was adopted or refused by the planner
        self.plans_adopted = 0

    def new_episode(self, state: np.ndarray) -> None:
        with self._lock:
            self._step_of_stamp.clear()
            self._waypoints = None
            self._hold = _at_rest(state)
            self._last_state = np.asarray(state, dtype=np.float64).copy()
            self._decided.clear()
            self.plans_adopted = 0

    def record_state(self, stamp_ns: int, step: int, state: np.ndarray) -> None:
        """The state of ``step`` went out stamped ``stamp_ns``."""
        with self._lock:
            self._step_of_stamp[int(stamp_ns)] = int(step)
            self._last_state = np.asarray(state, dtype=np.float64).copy()

    def offer(self, plan: TimedPlan) -> str:
        """Adopt, refuse or ignore a plan; returns what happened, for the log."""
        with self._lock:
            if plan.empty:
                # The planner could not plan for our goal: stop where we are rather than keep
                # following a plan made for another goal.
                self._waypoints = None
                self._hold = _at_rest(self._last_state)
                self._decided.set()
                return "empty plan: holding position"
            step = self._step_of_stamp.get(int(plan.start_stamp_ns))
            if step is None:
                return f"{IGNORED}: the plan starts from a state this episode did not publish (stale or foreign)"
            self._waypoints = waypoints_from_timed_poses(plan.times_ns, plan.xy, self.dt, plan.velocities)
            self._start_step = step
            self.plans_adopted += 1
            self._decided.set()
            return f"adopted: {len(self._waypoints)} waypoints from step {step}"

    def wait_decision(self, timeout_s: float) -> bool:
        return self._decided.wait(timeout_s)

    @property
    def following(self) -> bool:
        with self._lock:
            return self._waypoints is not None

    def action(self, state: np.ndarray, step: int) -> np.ndarray:
        """Diffuser's controller towards the plan's waypoint for ``step`` (or towards the hold point)."""
        with self._lock:
            if self._waypoints is None:
                target = self._hold
            else:
                target = waypoint_at(self._waypoints, max(step - self._start_step, 0))
        return diffuser_action(np.asarray(state, dtype=np.float64), target)


def _at_rest(state) -> np.ndarray:
    s = np.asarray(state, dtype=np.float64).copy()
    s[2:4] = 0.0
    return s


def episode_start_goal(sample_start_goal: Callable, seed: int, episode: int):
    """Episode i draws its start and goal from seed + i, as ``rgg eval`` does (same episodes)."""
    return sample_start_goal(np.random.default_rng(seed + episode))


@dataclass
class EpisodeResult:
    episode: int
    seed: int
    env: str
    start: list
    goal: list
    start_stamp_ns: int = 0        # stamp of the episode's first state (and of its goal_pose)
    steps: int = 0
    episode_return: float = 0.0
    normalized_score: float = 0.0
    success: bool = False          # the ball was within the goal radius at some step
    wall_contact: bool = False
    first_contact_step: int = -1
    plans_adopted: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


class EpisodeScore:
    """Accumulates one episode's return, contacts and success; D4RL-normalized via ``score_fn``."""

    def __init__(self, result: EpisodeResult, score_fn: Callable[[float], float]):
        self.result = result
        self._score_fn = score_fn

    def add(self, reward: float, wall_contact: bool) -> None:
        r = self.result
        if wall_contact and r.first_contact_step < 0:
            r.first_contact_step = r.steps
        r.wall_contact |= bool(wall_contact)
        r.episode_return += float(reward)
        r.steps += 1

    def finish(self, plans_adopted: int) -> EpisodeResult:
        r = self.result
        r.success = r.episode_return > 0
        r.normalized_score = float(self._score_fn(r.episode_return))
        r.plans_adopted = plans_adopted
        return r
