"""The topics every plan of planner_node goes out on, whichever front-end made it: ``plan`` (a
nav_msgs/Path: Maze2D's poses, the torso or the end effector), ``plan_attribution`` and
``plan_markers``. Lifecycle publishers, created at configure; a front-end adds its own."""
from __future__ import annotations

from typing import Callable

import numpy as np
from nav_msgs.msg import Path
from std_msgs.msg import Float32MultiArray
from visualization_msgs.msg import MarkerArray

from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile


class PlanOutputs:
    def __init__(self, node):
        self._node = node
        self._plan = node.create_lifecycle_publisher(Path, itf.PLAN.name, qos_profile(itf.PLAN))
        self._attribution = node.create_lifecycle_publisher(
            Float32MultiArray, itf.PLAN_ATTRIBUTION.name, qos_profile(itf.PLAN_ATTRIBUTION))
        self._markers = node.create_lifecycle_publisher(
            MarkerArray, itf.PLAN_MARKERS.name, qos_profile(itf.PLAN_MARKERS))

    def path(self, path: Path) -> None:
        self._plan.publish(path)

    def attribution(self, session, plan, markers: Callable[[np.ndarray, bool], MarkerArray]) -> None:
        """The plan's attribution, and its markers coloured by it (``markers(values, available)``)."""
        values, available = cv.plan_attribution(plan)
        label = cv.attribution_label(plan.method, session.planner.guidance.attribution, plan.stride, available)
        self._attribution.publish(cv.attribution_to_msg(values, label))
        self._markers.publish(markers(values, available))

    def no_plan(self, frame: str, stamp_ns: int, error: str) -> None:
        """An empty path, attribution and markers: followers stop following the previous plan."""
        self._plan.publish(cv.empty_path(frame, stamp_ns))
        self._attribution.publish(cv.attribution_to_msg([], f"no plan: {error}"))
        self._markers.publish(cv.clear_markers(frame, stamp_ns))

    def destroy(self) -> None:
        for publisher in (self._plan, self._attribution, self._markers):
            self._node.destroy_lifecycle_publisher(publisher)
