"""The headless simulators: Maze2D (gymnasium-robotics PointMaze on MuJoCo), the MuJoCo locomotion
envs and Kuka block stacking in PyBullet, with their renderers. The tasks' numbers they simulate
(maps, state layouts, scores) live in ``rgg_ros.tasks``."""
