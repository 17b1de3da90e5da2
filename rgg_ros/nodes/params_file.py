"""planner_node's parameters as a ROS 2 params file (``--params-file config/planner.yaml``): every
parameter with its description and default. The planner settings (method, sampler, guidance,
candidates) are written commented out: a parameter nobody gives takes the bundle's domain default
(``bundle:=hopper-medium`` alone serves value-guided diffuser), and a file that gave them all would
pin Maze2D's. Regenerate the shipped file with ``python -m rgg_ros.nodes.params_file > config/planner.yaml``.
"""
from __future__ import annotations

import json
import textwrap

from rgg_ros.interface.topics import PLANNER_NODE_NAME
from rgg_ros.nodes.planner_parameters import PARAMETERS, PLANNER_SETTINGS

COMMENT_WIDTH = 96


def yaml_value(value) -> str:
    """A parameter value as YAML writes it, typed as ROS reads it back (a double keeps its point)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, int):
        return str(value)
    return json.dumps(value)   # a quoted string: '' and 'true' stay strings


def planner_params_yaml() -> str:
    lines = ["# planner_node parameters: ros2 run rgg_ros planner_node --ros-args --params-file config/planner.yaml",
             "# (docs/ros-interface.md). Planner settings are commented out: left out, the bundle's task",
             "# chooses them (the value shown is Maze2D's); uncomment one to fix it for any bundle.",
             f"{PLANNER_NODE_NAME}:", "  ros__parameters:"]
    for p in PARAMETERS:
        when = "start-up only" if p.read_only else "configure time" if p.configure_time else "read for every plan"
        for text in textwrap.wrap(f"{p.description} [{p.type_name}, {when}]", COMMENT_WIDTH):
            lines.append(f"    # {text}")
        prefix = "    # " if p.name in PLANNER_SETTINGS else "    "
        lines.append(f"{prefix}{p.name}: {yaml_value(p.default)}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(planner_params_yaml(), end="")
