"""The three D4RL Maze2D layouts and the per-maze constants of D4RL's maze2d-*-v1 tasks.

The layouts are D4RL's (``#`` wall, ``O`` open, ``G`` goal), which gymnasium-robotics also ships as
``U_MAZE``, ``MEDIUM_MAZE`` and ``LARGE_MAZE`` (a test checks they agree). Rows count downwards,
columns to the right; world coordinates are gymnasium-robotics' (cell size 1.0, origin at the map
centre, y pointing up), see :class:`rgg_ros.tasks.maze_geometry.MazeGeometry`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MazeSpec:
    """Everything that defines one Maze2D task apart from the simulator itself."""

    name: str                      # "maze2d-large"
    layout: tuple[str, ...]        # D4RL rows, '#' wall, 'O' open, 'G' the single-task goal
    episode_steps: int             # D4RL max_episode_steps
    d4rl_random_score: float       # D4RL reference returns for normalized scores
    d4rl_expert_score: float

    @property
    def grid(self) -> np.ndarray:
        """1 where a wall is, 0 where the cell is open (int array, rows x cols)."""
        return np.array([[1 if ch == "#" else 0 for ch in row] for row in self.layout], dtype=np.int8)

    @property
    def goal_cell(self) -> tuple[int, int]:
        """(row, col) of D4RL's fixed single-task goal ('G')."""
        for r, row in enumerate(self.layout):
            c = row.find("G")
            if c >= 0:
                return (r, c)
        raise ValueError(f"{self.name}: layout has no goal cell 'G'")


UMAZE_LAYOUT = (
    "#####",
    "#GOO#",
    "###O#",
    "#OOO#",
    "#####",
)

MEDIUM_LAYOUT = (
    "########",
    "#OO##OO#",
    "#OO#OOO#",
    "##OOO###",
    "#OO#OOO#",
    "#O#OO#O#",
    "#OOO#OG#",
    "########",
)

LARGE_LAYOUT = (
    "############",
    "#OOOO#OOOOO#",
    "#O##O#O#O#O#",
    "#OOOOOO#OOO#",
    "#O####O###O#",
    "#OO#O#OOOOO#",
    "##O#O#O#O###",
    "#OO#OOO#OGO#",
    "############",
)

MAZE_SPECS: dict[str, MazeSpec] = {
    "maze2d-umaze": MazeSpec("maze2d-umaze", UMAZE_LAYOUT, 300, 23.85, 161.86),
    "maze2d-medium": MazeSpec("maze2d-medium", MEDIUM_LAYOUT, 600, 13.13, 277.39),
    "maze2d-large": MazeSpec("maze2d-large", LARGE_LAYOUT, 800, 6.7, 273.99),
}


def get_maze_spec(name: str) -> MazeSpec:
    """Look a maze up by its task name; the error lists the known names."""
    try:
        return MAZE_SPECS[name]
    except KeyError:
        raise ValueError(f"unknown maze {name!r}; known: {', '.join(sorted(MAZE_SPECS))}") from None
