"""The pose requests a Maze2D client sends planner_node, as PlanRequests: a goal on ``goal_pose``
and a nav_msgs/GetPlan call (the Nav2 actions build theirs in ``nav2_actions``)."""
from __future__ import annotations

import time

import numpy as np

from rgg_ros.interface import messages as cv
from rgg_ros.nodes.planning_session import PlanRequest

GET_PLAN_SLOT, GOAL_SLOT = "get_plan", "goal_pose"   # worker slots, service callers first


def goal_request(msg, plan_id: int) -> PlanRequest:
    """A PoseStamped goal; its start is the current pose, found when it is planned."""
    return PlanRequest(source=GOAL_SLOT, goal=cv.pose_xy(msg), goal_frame=msg.header.frame_id,
                       goal_stamp_ns=cv.stamp_to_ns(msg.header.stamp), received_s=time.perf_counter(),
                       plan_id=plan_id)


def get_plan_request(request, start_ns: int, plan_id: int, received_ns: int = 0) -> PlanRequest:
    """A GetPlan request stamped ``start_ns``, received at ``received_ns``, with its tolerance. A pose has no velocity: the start state is at rest.
    An unset start (every field its default) asks for the current pose: the newest odometry, or TF."""
    given = not cv.is_unset_pose(request.start)
    start = np.concatenate([cv.pose_xy(request.start), np.zeros(2)]) if given else None
    return PlanRequest(
        source=GET_PLAN_SLOT, goal=cv.pose_xy(request.goal), goal_frame=request.goal.header.frame_id,
        goal_stamp_ns=cv.stamp_to_ns(request.goal.header.stamp), received_s=time.perf_counter(),
        start=start, start_frame=request.start.header.frame_id if given else "",
        start_stamp_ns=start_ns if given else 0, plan_id=plan_id, tolerance=request.tolerance,
        received_stamp_ns=received_ns)
