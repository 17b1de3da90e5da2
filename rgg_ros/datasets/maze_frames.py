"""Maze2D coordinates: D4RL's frame to ours, and the check that a dataset's states lie in the maze.

D4RL's maze2d model puts cell (row i, col j) at (x, y) = (i, j); ours (gymnasium-robotics', which
Minari's PointMaze datasets use) puts its centre at (j + 0.5 - cols / 2, rows / 2 - i - 0.5). So
D4RL's x axis is our -y and its y axis our x: positions are shifted and rotated, velocities and
forces only rotated.
"""
from __future__ import annotations

import numpy as np

# A ball centre inside a wall is no physical state; MuJoCo's soft contacts let a few samples of
# long datasets graze one, so this share of states is tolerated before the frame is called wrong.
WALL_STATE_TOLERANCE = 1e-3


def d4rl_vectors_to_world(v: np.ndarray) -> np.ndarray:
    """(..., 2) velocities or forces in D4RL's axes -> ours (rotated, not shifted)."""
    v = np.asarray(v, dtype=np.float64)
    return np.stack([v[..., 1], -v[..., 0]], axis=-1)


def d4rl_positions_to_world(p: np.ndarray, env: str) -> np.ndarray:
    """(..., 2) positions in D4RL's maze2d frame -> ours."""
    from rgg_ros.tasks.maze_geometry import MazeGeometry

    g = MazeGeometry(env)
    p = np.asarray(p, dtype=np.float64)
    return np.stack([p[..., 1] + 0.5 - g.cols / 2.0, g.rows / 2.0 - p[..., 0] - 0.5], axis=-1)


def check_states_in_maze(xy: np.ndarray, env: str, where: str) -> None:
    """Refuse a dataset whose positions leave the map or sit inside walls (a dataset of another
    maze, or in another frame), naming how many and the first row."""
    from rgg_ros.tasks.maze_geometry import MazeGeometry

    bad = MazeGeometry(env).in_wall(xy, radius=0.0)
    if bad.mean() > WALL_STATE_TOLERANCE:
        first = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{where}: {int(bad.sum()):,} of {len(bad):,} states lie outside the map or inside a wall "
                         f"of {env} (first: row {first}, (x, y) = {np.round(xy[first], 3).tolist()}); a dataset "
                         f"of another maze or in another frame")


def check_maze_map(maze_map, env: str, where: str) -> None:
    """A PointMaze env spec's ``maze_map`` (1 wall, 0 or a letter open) against ``env``'s layout."""
    from rgg_ros.tasks.maze_maps import get_maze_spec

    walls = np.array([[1 if cell == 1 else 0 for cell in row] for row in maze_map], dtype=np.int8)
    ours = get_maze_spec(env).grid
    if walls.shape != ours.shape or not np.array_equal(walls, ours):
        raise ValueError(f"{where}: the env spec's maze_map ({walls.shape[0]} x {walls.shape[1]}) is not the "
                         f"layout of {env} ({ours.shape[0]} x {ours.shape[1]})")
