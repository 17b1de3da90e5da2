"""What a task is, as the planner, the evaluation and the nodes see it: the domain interface.

A domain names its state layout, checks starts and goals, turns them into the sampler's
conditions (inpainted knots), judges a plan's transitions feasible or not, turns planned knots
into what its controller executes, and owns its episode protocol and score normalization. The
planner, guidance and evaluation take a Domain and never import a simulator or a map; Maze2D is
the first implementation (``rgg_ros.domains.maze2d``).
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
    """One evaluation episode: where it starts and what it is asked to reach."""

    index: int
    seed: int
    start: np.ndarray
    goal: np.ndarray


class Domain(ABC):
    """One task family bound to one environment (``env``, e.g. ``maze2d-large``)."""

    family: str = ""
    env: str
    layout: StateLayout

    # ------------------------------------------------------------------ inputs and conditioning
    @abstractmethod
    def check_start(self, start) -> np.ndarray:
        """The start state as the planner conditions on it; PlanningInputError if it cannot."""

    @abstractmethod
    def check_goal(self, goal) -> np.ndarray:
        """The goal as a full state to inpaint; PlanningInputError if it cannot be planned for."""

    @abstractmethod
    def condition_knots(self, knots: int) -> tuple[int, int]:
        """Knot indices the start and the goal are inpainted at."""

    # ------------------------------------------------------------------ data
    def default_dataset(self) -> str:
        """Where the commands keep this environment's offline dataset."""
        return f"data/{self.env}.npz"

    @abstractmethod
    def load_dataset(self, path) -> dict:
        """The offline dataset's arrays (D4RL keys), checked."""

    # ------------------------------------------------------------------ plans
    @abstractmethod
    def infeasible_transitions(self, states: np.ndarray) -> np.ndarray:
        """(..., K - 1) bool: the transitions between consecutive planned knots (..., K, C) that
        this domain's feasibility check rejects (Maze2D: the segment crosses a wall)."""

    @abstractmethod
    def execution(self, states: np.ndarray, stride: int) -> Execution:
        """What the controller follows for planned knots (K, C) spaced ``stride`` steps apart."""

    # ------------------------------------------------------------------ evaluation protocol
    @abstractmethod
    def episode_tasks(self, seed: int, episodes: int, multi_task: bool) -> list[EpisodeTask]:
        """Episode i draws its task from seed + i, the same for every method."""

    @abstractmethod
    def open_simulator(self, multi_task: bool):
        """The simulator that runs this domain's episodes (closed by the caller)."""

    @abstractmethod
    def run_episode(self, sim, task: EpisodeTask, plan, strict: bool) -> dict:
        """Execute ``plan`` for ``task``; the episode's record (return, score, feasibility)."""

    @abstractmethod
    def normalized_score(self, episode_return: float) -> float:
        """The reference-normalized score x 100."""
