"""The tasks as numbers, below both the planner's domains and the simulators: Maze2D's maps and
geometry, the waypoint controller both sides share, the stacking state and score, the locomotion
envs' sizes and reference returns. Pure numpy: no simulator, no ROS, nothing else of rgg_ros."""
