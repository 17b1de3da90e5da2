"""Maze2D (gymnasium-robotics PointMaze) as a planning domain.

State (x, y, vx, vy); plans are conditioned by inpainting the start at knot 0 and the goal, at
rest, at the last knot. A transition is infeasible when its segment crosses a wall of the map.
Execution is open loop, as the paper's protocol: Diffuser's controller tracks per-step waypoints
interpolated between the strided knots until the time limit; ``strict`` ends an episode at its
first wall contact (what a robot that must not touch walls needs).
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rgg_ros.domains.base import (GOAL, GOAL_OCCUPIED, GOAL_OUTSIDE_MAP, INVALID_INPUT, START,
                                  START_OCCUPIED, START_OUTSIDE_MAP, Domain, EpisodeTask, Execution,
                                  MovedGoal, PlanningInputError, StateLayout)
from rgg_ros.tasks.waypoint_tracking import (controller_actions, diffuser_action,
                                                      interpolate_waypoints, waypoint_at)
from rgg_ros.tasks.maze_geometry import MazeGeometry
from rgg_ros.tasks.families import MAZE2D as FAMILY

LAYOUT = StateLayout(observations=("x", "y", "vx", "vy"))
# A start or goal is occupied when it lies inside a wall box (on a wall's face is free): the
# margin a goal moved within a tolerance keeps from the walls too.
WALL_MARGIN = 0.0
REFERENCE_FILE = Path(__file__).resolve().parents[2] / "sim_bridge" / "envs" / "reference_returns.json"


@dataclass
class Rollout:
    episode_return: float   # the paper's protocol: run to the time limit
    strict_return: float    # strict walls: the reward collected before the first wall contact
    contact_step: int       # first step touching a wall, -1 if none
    xy: np.ndarray          # executed positions


def run_plan(env, start, goal, waypoints, strict_walls: bool = False) -> Rollout:
    """Execute one plan with Diffuser's controller. One rollout gives both protocols' returns;
    ``strict_walls`` only stops the simulation at the first contact (nothing after it counts)."""
    obs = env.reset(start=start, goal=goal)
    xy = [obs[:2].copy()]
    ret, strict_ret, contact_step = 0.0, 0.0, -1
    for t in range(env.episode_steps):
        r = env.step(diffuser_action(obs, waypoint_at(waypoints, t)))
        obs = r.observation
        xy.append(obs[:2].copy())
        if r.wall_contact and contact_step < 0:
            contact_step = t
            if strict_walls:
                break
        ret += r.reward
        strict_ret += r.reward if contact_step < 0 else 0.0
    return Rollout(ret, strict_ret, contact_step, np.array(xy))


def own_references(env: str, multi_task: bool) -> dict | None:
    """Our random / expert returns (``rgg reference``) for own-normalized scores, if measured."""
    if not REFERENCE_FILE.is_file():
        return None
    table = json.loads(REFERENCE_FILE.read_text()).get("multi2d" if multi_task else "single", {})
    row = table.get(env)
    return None if row is None else {"random": row["random"]["return"]["mean"],
                                      "expert": row["expert"]["return"]["mean"]}


class Maze2DDomain(Domain):
    family = FAMILY
    layout = LAYOUT

    def __init__(self, env: str):
        self.env = env
        self.geometry = MazeGeometry(env)

    # ------------------------------------------------------------------ inputs and conditioning
    def check_start(self, start) -> np.ndarray:
        s = self._vector("start", start, (LAYOUT.observation_dim,))
        self._check_position("start", s[:2], START_OUTSIDE_MAP, START_OCCUPIED)
        return s

    def check_goal(self, goal) -> np.ndarray:
        g = self._vector("goal", goal, (2, LAYOUT.observation_dim))
        self._check_position("goal", g[:2], GOAL_OUTSIDE_MAP, GOAL_OCCUPIED)
        return np.concatenate([g[:2], np.zeros(2)])  # Diffuser's goal condition: at rest

    def goal_within_tolerance(self, goal, tolerance: float) -> MovedGoal:
        """A goal inside a wall or outside the map moves to the nearest free goal (at
        ``WALL_MARGIN`` from the walls) when that lies within ``tolerance`` meters; farther, it is
        refused (GOAL_OCCUPIED, or GOAL_OUTSIDE_MAP for a goal outside the map) naming the
        distance. A free goal is planned as given."""
        g = self._vector("goal", goal, (2, LAYOUT.observation_dim))
        try:
            self._check_position("goal", g[:2], GOAL_OUTSIDE_MAP, GOAL_OCCUPIED)
            return MovedGoal(goal, 0.0)
        except PlanningInputError as refused:
            nearest = self.geometry.nearest_free_point(g[:2], WALL_MARGIN)
            if nearest.distance <= tolerance:
                return MovedGoal(np.concatenate([nearest.xy, g[2:]]), nearest.distance)
            raise PlanningInputError(f"{refused}; the nearest free goal is {nearest.distance:.3g} m away, beyond "
                                     f"tolerance {tolerance:g}", refused.code) from None

    def condition_knots(self, knots: int) -> dict[str, int]:
        return {START: 0, GOAL: knots - 1}

    @staticmethod
    def _vector(what: str, value, sizes: tuple[int, ...]) -> np.ndarray:
        try:
            v = np.asarray(value, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError, OverflowError):
            raise PlanningInputError(f"{what} must be numbers, got {value!r:.80}", INVALID_INPUT) from None
        if v.size not in sizes:
            want = " or ".join(str(n) for n in sizes)
            raise PlanningInputError(f"{what} must have {want} values ({', '.join(LAYOUT.observations)}), "
                                     f"got {v.size}", INVALID_INPUT)
        if not np.all(np.isfinite(v)):
            raise PlanningInputError(f"{what} contains NaN or inf: {v.tolist()}", INVALID_INPUT)
        return v

    def _check_position(self, what: str, xy: np.ndarray, outside_code: str, occupied_code: str) -> None:
        if not self.geometry.in_map(xy):
            xmin, xmax, ymin, ymax = self.geometry.bounds
            raise PlanningInputError(f"{what} {xy.tolist()} is outside the map of {self.env} "
                                     f"(x in ({xmin}, {xmax}), y in ({ymin}, {ymax}))", outside_code)
        if self.geometry.in_wall(xy, radius=WALL_MARGIN):
            raise PlanningInputError(f"{what} {xy.tolist()} is inside a wall of {self.env} "
                                     f"(cell {tuple(int(v) for v in self.geometry.world_to_cell(xy))})",
                                     occupied_code)

    # ------------------------------------------------------------------ data
    def read_dataset(self, path) -> tuple[dict, dict]:
        from sim_bridge.data.dataset_io import load_dataset

        return load_dataset(path)

    def training_windows(self, arrays: dict, model_cfg):
        """Strided windows inside the expert's goal segments (``rgg_ros.data.windows``)."""
        from rgg_ros.data.windows import WindowSampler

        return WindowSampler(arrays["observations"], arrays["infos/goal"], arrays["timeouts"], model_cfg.knots,
                             model_cfg.stride)

    def labelling_tasks(self, arrays: dict, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A random recorded state as start, a random recorded expert goal (at rest) as goal, so
        the pairs cover the situations the data covers."""
        obs, goals = arrays["observations"], arrays["infos/goal"]
        starts = obs[rng.integers(0, len(obs), n)].astype(np.float64)
        ends = goals[rng.integers(0, len(goals), n)].astype(np.float64)
        return starts, np.concatenate([ends, np.zeros_like(ends)], axis=1)

    # ------------------------------------------------------------------ plans
    def infeasible_transitions(self, states: np.ndarray, radius: float = 0.0) -> np.ndarray:
        return self.geometry.plan_crossings(states, radius)

    def action_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """PointMaze's force range; the waypoint controller already keeps inside it."""
        return -np.ones(2), np.ones(2)

    def execution(self, states: np.ndarray, stride: int, actions: np.ndarray | None = None) -> Execution:
        # Diffuser's maze2d controller makes its own actions; planned ones (none here) are unused
        waypoints = interpolate_waypoints(states, stride)
        return Execution(waypoints=waypoints, actions=controller_actions(waypoints))

    # ------------------------------------------------------------------ evaluation protocol
    def episode_tasks(self, seed: int, episodes: int, multi_task: bool) -> list[EpisodeTask]:
        env = self.open_simulator(multi_task)
        try:
            pairs = [env.sample_start_goal(np.random.default_rng(seed + i)) for i in range(episodes)]
        finally:
            env.close()
        return [EpisodeTask(i, seed + i, np.asarray(s), np.asarray(g)) for i, (s, g) in enumerate(pairs)]

    def open_simulator(self, multi_task: bool):
        from sim_bridge.envs.maze2d import Maze2DEnv  # MuJoCo: only when episodes are run

        return Maze2DEnv(self.env, multi_task=multi_task)

    def run_episode(self, sim, task: EpisodeTask, plan, strict: bool) -> dict:
        roll = run_plan(sim, task.start, task.goal, plan.waypoints)
        ret = roll.strict_return if strict else roll.episode_return
        crossings = plan.infeasible
        inflated = self.infeasible_transitions(plan.states, self.geometry.ball_radius)
        return {
            "return": ret, "score": self.normalized_score(ret),
            "score_paper": self.normalized_score(roll.episode_return),
            "score_strict": self.normalized_score(roll.strict_return),
            "success": ret > 0, "artifact": bool(crossings.any()), "wall_crossings": int(crossings.sum()),
            "artifact_inflated": bool(inflated.any()),
            "wall_contact": roll.contact_step >= 0, "contact_step": roll.contact_step,
            "path_cells": self.geometry.path_length_cells(task.start[:2], task.goal),
            "_executed": roll.xy,
        }

    def normalized_score(self, episode_return: float) -> float:
        return self.reference_normalized(episode_return)

    def table_references(self) -> tuple[float, float, str]:
        spec = self.geometry.spec
        return spec.d4rl_random_score, spec.d4rl_expert_score, f"D4RL's reference returns of {self.env}"

    def own_references(self, multi_task: bool) -> dict | None:
        return own_references(self.env, multi_task)
