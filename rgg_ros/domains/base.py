"""What a task is, as the planner, the evaluation and the nodes see it: the domain interface.

A domain names its state layout, checks starts (and goals, where it has them), names the knots
each condition is inpainted at, judges a plan's transitions feasible or not, turns planned knots
into what its controller executes, and owns its episode protocol and score normalization. The
planner, guidance and evaluation take a Domain and never import a simulator or a map.

Two protocols: open loop (Maze2D, ``rgg_ros.domains.maze2d``: one plan per episode, conditioned on
start and goal, followed to the time limit) and closed loop (locomotion,
``rgg_ros.domains.locomotion``: no goal, a value function says what is good, the planner is
called at every control step and the first planned action is executed).
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np


class PlanningInputError(ValueError):
    """A start or goal the planner cannot plan for. ``code`` names the class of problem (the ROS
    result codes of ``rgg_ros.interface.topics`` use the same names)."""

    def __init__(self, message: str, code: str = "INVALID_INPUT"):
        super().__init__(message)
        self.code = code


# PlanningInputError codes
INVALID_INPUT = "INVALID_INPUT"          # NaN, wrong size, beyond the data's range
START_OUTSIDE_MAP, GOAL_OUTSIDE_MAP = "START_OUTSIDE_MAP", "GOAL_OUTSIDE_MAP"
START_OCCUPIED, GOAL_OCCUPIED = "START_OCCUPIED", "GOAL_OCCUPIED"


@dataclass(frozen=True)
class StateLayout:
    """Names of the planned channels: observations (conditioned on) then actions (if planned)."""

    observations: tuple[str, ...]
    actions: tuple[str, ...] = ()

    @property
    def observation_dim(self) -> int:
        return len(self.observations)


@dataclass(frozen=True)
class Execution:
    """What a controller follows: per-step waypoints and the actions that track them."""

    waypoints: np.ndarray       # (steps + 1, observation_dim)
    actions: np.ndarray         # (steps, action_dim)


@dataclass(frozen=True)
class EpisodeTask:
    """One evaluation episode: where it starts and what it is asked to reach (None: no goal)."""

    index: int
    seed: int
    start: np.ndarray
    goal: np.ndarray | None


@dataclass(frozen=True)
class MovedGoal:
    """A goal as it is planned, and how far it lies from the goal that was asked for."""

    goal: object          # the goal to plan for (the one asked for when ``moved_m`` is 0)
    moved_m: float        # meters between the goal asked for and ``goal``


# Names of the conditions a domain inpaints (``condition_knots``)
START, GOAL = "start", "goal"


class Domain(ABC):
    """One task family bound to one environment (``env``, e.g. ``maze2d-large``)."""

    family: str = ""
    env: str
    layout: StateLayout
    has_goal: bool = True        # plans are conditioned on a goal (Maze2D) or not (locomotion)
    value_guided: bool = False   # the reference planner is guided by a value function J
    closed_loop: bool = False    # episodes replan every step (``run_closed_loop``), not once
    default_episodes: int = 200  # the evaluation's episode count when none is given
    max_normalized_input: float = 3.0  # a start farther out (in normalized units) is refused
    control_dt: float | None = None    # simulated seconds between planned knots' steps, where the domain knows it
    has_task_value: bool = False       # J is computed exactly by ``task_value_function``, not learned

    # ------------------------------------------------------------------ inputs and conditioning
    @abstractmethod
    def check_start(self, start) -> np.ndarray:
        """The start state as the planner conditions on it; PlanningInputError if it cannot."""

    def check_goal(self, goal) -> np.ndarray | None:
        """The goal as a full state to inpaint; PlanningInputError if it cannot be planned for.
        A domain without goals takes none."""
        if goal is not None:
            raise PlanningInputError(f"{self.env} plans take no goal (got {goal!r:.80})", INVALID_INPUT)
        return None

    def goal_within_tolerance(self, goal, tolerance: float) -> "MovedGoal":
        """The goal to plan for when a goal that cannot be planned may move up to ``tolerance``
        meters (nav_msgs/GetPlan's ``tolerance``). A domain without a notion of free space
        plans the goal as given (``check_goal`` judges it)."""
        return MovedGoal(goal, 0.0)

    @abstractmethod
    def condition_knots(self, knots: int) -> dict[str, int]:
        """The knot index each named condition (START, and GOAL where the domain has goals) is
        inpainted at."""

    def training_defaults(self) -> dict:
        """Model settings ``rgg train diffuser`` uses for this env where no flag sets them."""
        return {}

    def planner_defaults(self, method: str | None = None):
        """The PlannerConfig this domain's plans are drawn with unless told otherwise (for
        ``method`` where given: a domain may set other guidance per method)."""
        from rgg_ros.planner_config import PlannerConfig

        return PlannerConfig() if method is None else PlannerConfig(method=method)

    def task_value_function(self, normalizer):
        """A value function J this domain computes exactly from the plan (instead of a learned
        ``<bundle>-value``), or None. Its ``bind_goals`` takes the goals of the plans to draw."""
        return None

    gap_readings: tuple[str, ...] = ("default",)   # the named ways this domain reads the gap

    def gap_config(self, reading: str | None = None):
        """How this domain's restoration gap is read (``rgg_ros.guidance.restoration_gap.GapConfig``);
        ``reading``: one of ``gap_readings`` (None: the first, the default)."""
        from rgg_ros.guidance.restoration_gap import GapConfig

        self._check_reading(reading)
        return GapConfig()

    def ranking_gap_config(self):
        """The gap gap-rank measures for every candidate at planning time (default: ``gap_config()``)."""
        return self.gap_config()

    def _check_reading(self, reading: str | None) -> str:
        reading = reading or self.gap_readings[0]
        if reading not in self.gap_readings:
            raise ValueError(f"unknown gap reading {reading!r} for {self.family}; expected one of "
                             f"{', '.join(self.gap_readings)}")
        return reading

    # ------------------------------------------------------------------ data
    def labelling_tasks(self, arrays: dict, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray | None]:
        """``n`` (starts, goals) drawn from the dataset for the gap predictor's labelled plans
        (goals None in a domain without goals)."""
        raise NotImplementedError(f"{self.env}: no labelling tasks defined")

    def default_dataset(self) -> str:
        """Where the commands keep this environment's offline dataset."""
        return f"data/{self.env}.npz"

    @property
    def shipped_model(self) -> str:
        """The name of the shipped Diffuser bundle that plans this environment."""
        return self.env

    @abstractmethod
    def read_dataset(self, path) -> tuple[dict, dict]:
        """The offline dataset's arrays (D4RL keys), checked, and its sidecar (with ``content_sha256``)."""

    def training_windows(self, arrays: dict, model_cfg):
        """The sampler of Diffuser training windows for ``model_cfg`` (``sample(batch, rng)`` gives
        (B, K, C) in world units), cut from the dataset's arrays."""
        raise NotImplementedError(f"{self.env}: no training windows defined")

    def fit_normalizer(self, windows, arrays: dict):
        """The normalizer a new model of this domain is fitted with: each observation's data limits
        mapped to [-1, 1] (Diffuser's choice for state-only plans)."""
        from rgg_ros.diffusion.normalizers import LimitsNormalizer

        return LimitsNormalizer.fit(arrays["observations"])

    def load_dataset(self, path) -> dict:
        """The offline dataset's arrays (D4RL keys), checked."""
        return self.read_dataset(path)[0]

    # ------------------------------------------------------------------ plans
    @abstractmethod
    def infeasible_transitions(self, states: np.ndarray) -> np.ndarray:
        """(..., K - 1) bool: the transitions between consecutive planned knots (..., K, C) that
        this domain's feasibility check rejects (Maze2D: the segment crosses a wall)."""

    def check_plan(self, states: np.ndarray, actions: np.ndarray | None) -> np.ndarray | None:
        """The feasibility check of one plan's (K, O) states and (K, A) planned actions (None when
        actions are not planned); None when the check cannot be made."""
        return self.infeasible_transitions(states)

    def transition_errors(self, states: np.ndarray, actions: np.ndarray | None) -> np.ndarray | None:
        """(K - 1,) how wrong each transition is, in the units of the domain's check; None where the
        check is a yes/no answer (Maze2D's wall crossings)."""
        return None

    def judge_plan(self, states: np.ndarray, actions: np.ndarray | None) -> tuple[np.ndarray | None, np.ndarray | None]:
        """(``check_plan``, ``transition_errors``) of one plan; a domain whose flags come from its
        errors overrides it to simulate the plan once."""
        return self.check_plan(states, actions), self.transition_errors(states, actions)

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(low, high) of the actions its controller sends, each (A,); None: unbounded. Planned
        actions outside are clipped and counted (``rgg_ros.action_bounds``)."""
        return None

    @abstractmethod
    def execution(self, states: np.ndarray, stride: int, actions: np.ndarray | None = None) -> Execution:
        """What the controller follows for planned knots (K, O) spaced ``stride`` steps apart,
        with the planned actions (K, A) where the model plans them."""

    # ------------------------------------------------------------------ evaluation protocol
    @abstractmethod
    def episode_tasks(self, seed: int, episodes: int, multi_task: bool) -> list[EpisodeTask]:
        """Episode i draws its task from seed + i, the same for every method."""

    @abstractmethod
    def open_simulator(self, multi_task: bool):
        """The simulator that runs this domain's episodes (closed by the caller)."""

    def run_episode(self, sim, task: EpisodeTask, plan, strict: bool) -> dict:
        """Open loop: execute ``plan`` for ``task``; the episode's record (return, score, feasibility)."""
        raise NotImplementedError(f"{self.env} runs closed-loop episodes (run_closed_loop)")

    def run_closed_loop(self, planner, tasks: list[EpisodeTask], seed: int, progress=None) -> list[dict]:
        """Closed loop: run every task's episode, calling ``planner`` at every control step; one
        record per task. ``progress(n)`` is called as episodes finish."""
        raise NotImplementedError(f"{self.env} runs open-loop episodes (run_episode)")

    @abstractmethod
    def normalized_score(self, episode_return: float) -> float:
        """The reference-normalized score x 100."""

    # A dataset's own reference returns (``rgg_ros.datasets.imported.ReferenceReturns``: random,
    # expert, source), set by a command that reads one; None: the domain's table.
    score_reference = None

    def table_references(self) -> tuple[float, float, str] | None:
        """(random return, expert return, where from) of the domain's own table; None where the
        score is not a normalized return."""
        return None

    def score_references(self) -> dict | None:
        """The returns the normalized score maps to 0 and 100, and where they come from."""
        if self.score_reference is not None:
            r = self.score_reference
            return {"random": r.random, "expert": r.expert, "source": r.source}
        table = self.table_references()
        return None if table is None else dict(zip(("random", "expert", "source"), table))

    def reference_normalized(self, episode_return: float) -> float:
        """100 (R - R_random) / (R_expert - R_random) with ``score_references()``."""
        refs = self.score_references()
        return 100.0 * (episode_return - refs["random"]) / (refs["expert"] - refs["random"])
