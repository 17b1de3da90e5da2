"""planner_node and sim_bridge_node on a full ROS 2 install, in one namespace.

    ros2 launch rgg_ros rgg.launch.py [namespace:=rgg] [bundle:=maze2d-large] [env:=maze2d-large]
                                      [autostart:=true] [episodes:=0]

The planner takes the installed parameters file (share/rgg_ros/config/planner.yaml) with
``bundle`` and ``autostart`` from the arguments; the bridge simulates ``env`` (the planner plans
its bundle's own task). ``autostart`` is true here, as a node run on its own needs: set it false
where a lifecycle manager (Nav2's lifecycle_manager) configures and activates planner_node. The
default namespace keeps the topics (``/rgg/plan``, ``/rgg/goal_pose``) apart from Nav2's ``/plan``
and ``/goal_pose``. RViz: ``rviz2 -d share/rgg_ros/rviz/rgg.rviz`` (namespace rgg).

Needs the ``launch`` and ``launch_ros`` packages of a ROS 2 install (not part of the pip venv,
whose nodes ``rgg demo`` starts with its own launcher).
"""
import os

import yaml
from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "rgg_ros"
ARGUMENTS = {
    "namespace": ("rgg", "namespace of both nodes and their topics"),
    "bundle": ("maze2d-large", "planner_node's bundle: a shipped name or a bundle folder"),
    "env": ("maze2d-large", "the task sim_bridge_node simulates"),
    "autostart": ("true", "planner_node walks itself to active; false under a lifecycle manager"),
    "episodes": ("0", "episodes sim_bridge_node runs before it exits (0: until stopped)"),
}


def planner_parameters() -> dict:
    """The installed parameters file's values for planner_node. Read here rather than passed as a
    file because the file's node key (``planner_node``) would not match the namespaced node."""
    path = os.path.join(get_package_share_directory(PACKAGE), "config", "planner.yaml")
    with open(path) as f:
        return yaml.safe_load(f)["planner_node"]["ros__parameters"]


def generate_launch_description() -> LaunchDescription:
    arg = LaunchConfiguration
    planner = Node(package=PACKAGE, executable="planner_node", name="planner_node", namespace=arg("namespace"),
                   output="screen",
                   parameters=[planner_parameters(), {"bundle": arg("bundle"), "autostart": arg("autostart")}])
    bridge = Node(package=PACKAGE, executable="sim_bridge_node", name="sim_bridge_node", namespace=arg("namespace"),
                  output="screen", parameters=[{"env": arg("env"), "episodes": arg("episodes")}])
    declared = [DeclareLaunchArgument(name, default_value=default, description=text)
                for name, (default, text) in ARGUMENTS.items()]
    return LaunchDescription([*declared, planner, bridge])
