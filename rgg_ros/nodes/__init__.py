"""ROS 2 glue of the planner: the planner node and its plain helpers (parameters, planning
session, planning thread, latest state), tested without a ROS graph where they can be. Programs
that start and watch nodes live in ``rgg_ros.harness``."""
