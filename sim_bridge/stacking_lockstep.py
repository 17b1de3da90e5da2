"""One block-stacking episode driven by plans over ROS (numpy and the simulator: no ROS).

The bridge publishes the state, waits for the plan made from it (its two parts, matched by
stamp: the arm's JointTrajectory of 7 joint angles per point and the gripper's of 4 attach values
per point), turns them into one action per control step (``plan_actions``: the joints linear
between points at the control steps, as a joint_trajectory_controller interpolates positions;
each attach value switching at the point that shows it, as the planning domain's execution does;
past the last point the last action is held) and executes the whole plan, ``PLAN_STEPS`` control
steps; then plans again. Three plans
make an episode (384 steps). Score: the reward (tower height; conditional: correct pairs of the
goal order) over 3, in percent.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from rgg_ros.interface.messages import NS_PER_S
from rgg_ros.interface.stacking_messages import ARM_JOINTS, ATTACH_JOINTS, N_ARM_JOINTS, StackingTrajectory
from rgg_ros.tasks.stacking_spec import StackingConfig, stacking_score
from sim_bridge.plan_follower import InvalidPlan

PLANS_PER_EPISODE = 3
PLAN_STEPS = 128                                   # control steps each plan is executed for
EPISODE_STEPS = PLANS_PER_EPISODE * PLAN_STEPS     # 384, the task's episode length
MAX_PLAN_POINTS = 2 * EPISODE_STEPS + 1            # a plan longer than two episodes is refused unread
TIME_TOLERANCE_NS = 1_000                          # a point stamped within 1 us of a step belongs to it
# A joint target this far (rad) or less beyond its limit is clipped without being counted: a
# state read at the limit and sent as float32 lands a few microradians outside it.
LIMIT_TOLERANCE = 1e-3
CONDITIONAL_SUFFIX = "-conditional"


def control_dt(cfg: StackingConfig = StackingConfig()) -> float:
    return cfg.substeps / 240.0


def checked_part(part: StackingTrajectory, names: tuple[str, ...], what: str, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(times_ns (N,), values (N, len(names))) of one part of a plan; InvalidPlan naming its problem."""
    if tuple(part.joint_names) != names:
        raise InvalidPlan(f"{what} joint_names {', '.join(map(str, part.joint_names))[:200]!r}; expected "
                          f"{', '.join(names)}")
    if not part.positions:
        raise InvalidPlan(f"the {what} has no points")
    if len(part.positions) > MAX_PLAN_POINTS:
        raise InvalidPlan(f"the {what} has {len(part.positions)} points, more than {MAX_PLAN_POINTS}")
    for i, row in enumerate(part.positions):
        if len(row) != len(names):
            raise InvalidPlan(f"{what} point {i} carries {len(row)} positions, expected {len(names)}")
    values = np.asarray(part.positions, dtype=np.float64)
    if not np.isfinite(values).all():
        raise InvalidPlan(f"a planned {what} value is NaN or inf (point "
                          f"{int(np.argmax(~np.isfinite(values).all(axis=1)))})")
    times = np.asarray(part.times_ns, dtype=np.int64)
    if times[0] < 0 or np.any(np.diff(times) <= 0):
        raise InvalidPlan(f"{what} time_from_start must start at >= 0 and strictly increase")
    if times[-1] > 2 * EPISODE_STEPS * dt * NS_PER_S:
        raise InvalidPlan(f"the {what} spans {times[-1] / NS_PER_S:.1f} s, more than two episodes")
    return times, values


def plan_actions(arm: StackingTrajectory, attach: StackingTrajectory, dt: float, steps: int, lower: np.ndarray,
                 upper: np.ndarray) -> tuple[np.ndarray, int]:
    """(steps, 11) actions of control steps 1..steps from a plan's arm trajectory (the 7 joints) and
    its attach trajectory (``block<i>_attach``), and how many joint targets were clipped to the
    joint limits. InvalidPlan names the problem of a plan that must not be executed: other joints,
    a point without a value per joint, NaN or inf, times that do not increase, no points at all
    (an empty plan is the planner saying it has none: the caller ends the episode instead)."""
    times, angles = checked_part(arm, ARM_JOINTS, "arm trajectory", dt)
    attach_times, held = checked_part(attach, ATTACH_JOINTS, "attach trajectory", dt)
    t = np.arange(1, steps + 1) * round(dt * NS_PER_S)
    joints = np.stack([np.interp(t, times, angles[:, j]) for j in range(N_ARM_JOINTS)], axis=-1)
    # an attach value switches at the point that shows it, never between two (a half-held block)
    at = np.minimum(np.searchsorted(attach_times, t - TIME_TOLERANCE_NS, side="left"), len(attach_times) - 1)
    clipped = int(np.sum((joints < lower - LIMIT_TOLERANCE) | (joints > upper + LIMIT_TOLERANCE)))
    return np.concatenate([np.clip(joints, lower, upper), held[at]], axis=-1), clipped


def hold_actions(state: np.ndarray, steps: int) -> np.ndarray:
    """Hold the joints where they are and every block as it is held (no plan for this state)."""
    attached = np.array([state[N_ARM_JOINTS + b * 8 + 7] for b in range(4)], dtype=np.float64)
    return np.tile(np.concatenate([state[:N_ARM_JOINTS], attached]), (steps, 1))


@dataclass
class StackingRecord:
    episode: int
    seed: int
    env: str
    goal_order: list = field(default_factory=list)   # bottom block first (the conditional task's goal)
    episode_return: float = 0.0     # the reward: tower height, or correct pairs of the goal order (conditional)
    normalized_score: float = 0.0   # reward / 3, percent
    tower_height: int = 0
    correct_pairs: int = 0
    steps: int = 0
    plans_applied: int = 0
    held_plans: int = 0             # plan slots without a plan in time: the arm held still
    planner_refused: bool = False   # the planner refused a state (an empty plan): the episode ended there
    clipped_targets: int = 0        # planned joint targets outside the joint limits (clipped)
    refused_plans: int = 0

    def to_dict(self) -> dict:
        return asdict(self)


class StackingEpisode:
    """``StackingStepper`` episode ``seed``: ``execute(action)`` per control step, ``result`` at the end."""

    def __init__(self, stepper, env_name: str, index: int, seed: int, max_steps: int):
        self.stepper = stepper
        self.conditional = env_name.endswith(CONDITIONAL_SUFFIX)
        self.max_steps = max_steps or EPISODE_STEPS
        self.state = stepper.reset_episode(seed)
        self.record = StackingRecord(index, seed, env_name, [int(b) for b in stepper.env.goal_order])

    @property
    def t(self) -> int:
        return self.record.steps

    @property
    def done(self) -> bool:
        return self.record.steps >= self.max_steps

    def steps_of_next_plan(self) -> int:
        return min(PLAN_STEPS, self.max_steps - self.record.steps)

    def execute(self, action: np.ndarray) -> np.ndarray:
        self.state = self.stepper.execute(action)
        self.record.steps += 1
        return self.state

    def result(self) -> StackingRecord:
        r = self.record
        r.tower_height = int(self.stepper.reward())
        r.correct_pairs = int(self.stepper.reward(np.asarray(r.goal_order)))
        r.episode_return = float(r.correct_pairs if self.conditional else r.tower_height)
        r.normalized_score = float(stacking_score(r.episode_return))
        return r
