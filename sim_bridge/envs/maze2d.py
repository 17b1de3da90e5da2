"""Maze2D task on gymnasium-robotics' PointMaze (MuJoCo), headless, with D4RL maze2d semantics.

- observation (x, y, vx, vy) in world coordinates, action (fx, fy) clipped to [-1, 1];
- sparse reward 1.0 while the ball is within ``goal_radius`` of the goal. We use D4RL's 0.5 (the
  radius its reference scores were measured with); gymnasium-robotics itself uses 0.45;
- episodes last 300 / 600 / 800 steps and continue after the goal is reached (no termination);
- single-task: the goal is the centre of D4RL's fixed goal cell; Multi2D: a random open cell each
  episode (plus D4RL's uniform +-0.1 jitter), different from the start cell;
- reset: a random open cell centre plus uniform +-0.1 jitter, velocity N(0, 0.1^2), as D4RL.

We drive PointMaze's own MuJoCo point environment (its action and velocity clipping included) and
keep goal and reward logic here, because PointMaze re-samples goals in continuing mode.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from rgg_ros.tasks.maze_geometry import MazeGeometry
from rgg_ros.tasks.maze_maps import get_maze_spec

D4RL_GOAL_RADIUS = 0.5
RESET_JITTER = 0.1
RESET_VELOCITY_STD = 0.1


@dataclass
class StepResult:
    observation: np.ndarray
    reward: float
    truncated: bool
    wall_contact: bool


class Maze2DEnv:
    """One Maze2D simulator. ``reset`` then ``step`` until ``truncated``."""

    def __init__(self, name: str, multi_task: bool = False, goal_radius: float = D4RL_GOAL_RADIUS,
                 episode_steps: int | None = None):
        os.environ.setdefault("MUJOCO_GL", "egl")  # never opens a window; we never render through it
        from gymnasium_robotics.envs.maze.point_maze import PointMazeEnv  # heavy import, kept local
        import mujoco

        self.spec = get_maze_spec(name)
        self.name = name
        self.geometry = MazeGeometry(self.spec)
        self.multi_task = bool(multi_task)
        self.goal_radius = float(goal_radius)
        self.episode_steps = int(episode_steps or self.spec.episode_steps)
        self._maze_env = PointMazeEnv(maze_map=self.geometry.grid.tolist(), continuing_task=True)
        self._point = self._maze_env.point_env
        model = self._point.model
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(model.ngeom)]
        self._ball_geom = names.index("particle_geom")
        self._wall_geoms = np.array([i for i, n in enumerate(names) if n and n.startswith("block_")])
        self._target_site = self._maze_env.target_site_id
        self.rng = np.random.default_rng()
        self.goal = np.zeros(2)
        self.t = 0
        self._obs = np.zeros(4)

    # ------------------------------------------------------------------ episode control
    def sample_start_goal(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Draw a start state and a goal the way ``reset`` does (used for batched evaluation)."""
        cells = self.geometry.open_cells
        start_cell = cells[rng.integers(len(cells))]
        if self.multi_task:
            others = cells[np.any(cells != start_cell, axis=1)]
            goal_cell = others[rng.integers(len(others))]
            goal = self.geometry.cell_to_world(goal_cell) + rng.uniform(-RESET_JITTER, RESET_JITTER, 2)
        else:
            goal = self.geometry.cell_to_world(self.spec.goal_cell)
        pos = self.geometry.cell_to_world(start_cell) + rng.uniform(-RESET_JITTER, RESET_JITTER, 2)
        vel = rng.normal(0.0, RESET_VELOCITY_STD, 2)
        return np.concatenate([pos, vel]), goal

    def reset(self, seed: int | None = None, start: np.ndarray | None = None,
              goal: np.ndarray | None = None) -> np.ndarray:
        """Start an episode. A seed makes the drawn start and goal deterministic."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        drawn_start, drawn_goal = self.sample_start_goal(self.rng)
        start = drawn_start if start is None else np.asarray(start, dtype=np.float64)
        self.goal = drawn_goal if goal is None else np.asarray(goal, dtype=np.float64)[:2].copy()
        if start.shape != (4,) or not np.all(np.isfinite(start)):
            raise ValueError(f"start state must be 4 finite numbers (x, y, vx, vy), got {start!r}")
        if self.geometry.in_wall(start[:2], radius=0.0):
            raise ValueError(f"start position {start[:2]} is inside a wall of {self.name}")
        self._point.set_state(start[:2].copy(), start[2:].copy())
        self.set_goal(self.goal)
        self.t = 0
        self._obs = np.asarray(start, dtype=np.float64).copy()
        return self._obs.copy()

    def set_goal(self, goal) -> None:
        """Move the goal mid-episode (the data collector does, on arrival)."""
        self.goal = np.asarray(goal, dtype=np.float64)[:2].copy()
        self._point.model.site_pos[self._target_site][:2] = self.goal

    def step(self, action) -> StepResult:
        """Advance one simulator step (dt = 0.01 s)."""
        obs, *_ = self._point.step(np.asarray(action, dtype=np.float64))
        self._obs = obs
        self.t += 1
        reward = float(np.linalg.norm(obs[:2] - self.goal) <= self.goal_radius)
        return StepResult(obs.copy(), reward, self.t >= self.episode_steps, self.wall_contact())

    def wall_contact(self) -> bool:
        """Does the ball touch a wall now? Read from MuJoCo's contact list (the ground is no wall)."""
        data = self._point.data
        for i in range(data.ncon):
            c = data.contact[i]
            pair = (c.geom1, c.geom2)
            if self._ball_geom in pair:
                other = pair[1] if pair[0] == self._ball_geom else pair[0]
                if other in self._wall_geoms:
                    return True
        return False

    @property
    def observation(self) -> np.ndarray:
        return self._obs.copy()

    @property
    def dt(self) -> float:
        return float(self._point.dt)

    def normalized_score(self, episode_return: float) -> float:
        """D4RL-normalized score x 100."""
        lo, hi = self.spec.d4rl_random_score, self.spec.d4rl_expert_score
        return 100.0 * (episode_return - lo) / (hi - lo)

    def close(self) -> None:
        self._maze_env.close()
