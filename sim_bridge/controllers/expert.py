"""The data-collecting expert (D4RL's recipe): grid shortest path to the goal, PD on its waypoints."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rgg_ros.tasks.maze_geometry import MazeGeometry


@dataclass(frozen=True)
class ExpertConfig:
    kp: float = 10.0            # D4RL's waypoint controller gains: a = kp (wp - x) - kd v
    kd: float = 1.0
    action_noise: float = 0.1   # std of Gaussian noise added to each action before clipping
    arrival_radius: float = 0.1  # D4RL's solve threshold: the goal counts as reached within this


class ShortestPathExpert:
    """Follows a four-connected grid shortest path: aims at the centre of the next cell on it.

    Aiming one cell ahead (instead of stopping at every centre) keeps the ball moving; because the
    path is four-connected, the cut corner stays more than a ball radius away from the wall corner.
    Inside the goal cell it aims at the goal itself.
    """

    def __init__(self, geometry: MazeGeometry, config: ExpertConfig = ExpertConfig()):
        self.geometry = geometry
        self.config = config

    def waypoint(self, position: np.ndarray, goal: np.ndarray) -> np.ndarray:
        g = self.geometry
        cell = _cell_of(g, position)
        goal_cell = _cell_of(g, goal)
        if cell == goal_cell or not g.is_open_cell(cell):
            return np.asarray(goal, dtype=np.float64)
        nxt = g.next_cell(cell, goal_cell)
        return np.asarray(goal, dtype=np.float64) if nxt == goal_cell else g.cell_to_world(nxt)

    def act(self, obs: np.ndarray, goal: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        wp = self.waypoint(obs[:2], goal)
        action = self.config.kp * (wp - obs[:2]) - self.config.kd * obs[2:4]
        if rng is not None and self.config.action_noise > 0:
            action = action + rng.normal(0.0, self.config.action_noise, 2)
        return np.clip(action, -1.0, 1.0)

    def arrived(self, obs: np.ndarray, goal: np.ndarray) -> bool:
        return bool(np.linalg.norm(obs[:2] - goal) <= self.config.arrival_radius)


def _cell_of(g: MazeGeometry, xy) -> tuple[int, int]:
    # Scalar version of MazeGeometry.world_to_cell: this runs every simulator step.
    return (int(np.floor((g.y_center - xy[1]) / g.cell_size)), int(np.floor((xy[0] + g.x_center) / g.cell_size)))
