"""Maze2D simulators (gymnasium-robotics PointMaze on MuJoCo) and their geometry."""
from sim_bridge.envs.maze_maps import MAZE_SPECS, MazeSpec, get_maze_spec
from sim_bridge.envs.geometry import MazeGeometry

__all__ = ["MAZE_SPECS", "MazeSpec", "get_maze_spec", "MazeGeometry"]
