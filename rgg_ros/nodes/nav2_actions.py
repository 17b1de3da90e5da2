"""Nav2's planner actions on planner_node: ``compute_path_to_pose`` and ``compute_path_through_poses``.

What Nav2's planner_server serves and bt_navigator's ComputePathToPose / ComputePathThroughPoses
BT nodes (and nav2_simple_commander's getPath / getPathThroughPoses) call. A goal becomes a
request on the node's planning thread, in a slot of its own per action: a newer goal of the same
action supersedes one still waiting (that one aborts, UNKNOWN, "superseded"), the plan in progress
is finished. ``planner_id`` names the method ('' the configured one), ``use_start`` false plans
from the current pose (the newest odometry, or TF: ``rgg_ros.nodes.frames``). A cancel request
stops the plan at its next denoising step. Results
carry the action's own numbering of our result codes (``rgg_ros.interface.nav2_messages``) and
``error_msg``; every request also gets its status on ``plan_result`` as the other requests do.

nav2_msgs is optional: where it cannot be imported the node runs without these actions and says
so once (``unavailable_reason``).
"""
from __future__ import annotations

import time

import numpy as np

from rgg_ros.interface import messages as cv
from rgg_ros.interface.optional_interfaces import missing_reason
from rgg_ros.interface.topics import PlanResultCode, clip
from rgg_ros.nodes.planning_session import PlanRequest
from rgg_ros.nodes.through_poses import LegsRequest
from rgg_ros.planner import PlanningInputError

COMPUTE_PATH_TO_POSE = "compute_path_to_pose"
COMPUTE_PATH_THROUGH_POSES = "compute_path_through_poses"
ACTION_SLOTS = (COMPUTE_PATH_TO_POSE, COMPUTE_PATH_THROUGH_POSES)
# How often a waiting goal looks for its client's cancel request: the plan then stops at its next
# denoising step, so a cancel takes about this plus one step.
CANCEL_POLL_S = 0.02


def unavailable_reason() -> str | None:
    """Why the actions cannot be served here (None: they can)."""
    return missing_reason("nav2_msgs.action", ("ComputePathThroughPoses", "ComputePathToPose"),
                          f"the Nav2 planner actions {COMPUTE_PATH_TO_POSE} and {COMPUTE_PATH_THROUGH_POSES} "
                          f"are not served")


class Nav2PlannerActions:
    """The two action servers of ``node`` (a PlannerNode): they live as long as the node and
    reject goals while it is not active, as Nav2's servers do."""

    def __init__(self, node):
        from nav2_msgs.action import ComputePathThroughPoses, ComputePathToPose
        from rclpy.action import ActionServer, CancelResponse
        from rclpy.callback_groups import ReentrantCallbackGroup

        self._node = node
        group = ReentrantCallbackGroup()   # a goal's callback waits for its plan: others go on meanwhile
        common = dict(goal_callback=self._on_goal, cancel_callback=lambda _: CancelResponse.ACCEPT,
                      callback_group=group)
        self._to_pose = ComputePathToPose
        self._through_poses = ComputePathThroughPoses
        self._servers = [
            ActionServer(node, ComputePathToPose, COMPUTE_PATH_TO_POSE, execute_callback=self._execute_to_pose,
                         **common),
            ActionServer(node, ComputePathThroughPoses, COMPUTE_PATH_THROUGH_POSES,
                         execute_callback=self._execute_through_poses, **common),
        ]

    def destroy(self) -> None:
        for server in self._servers:
            server.destroy()
        self._servers = []

    def _on_goal(self, _request):
        from rclpy.action import GoalResponse

        if self._node.worker is None:
            self._node.get_logger().warning("Nav2 planner action goal rejected: the node is not active")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _execute_to_pose(self, goal_handle):
        g = goal_handle.request
        return self._serve(goal_handle, self._to_pose.Result, COMPUTE_PATH_TO_POSE, [g.goal], g)

    def _execute_through_poses(self, goal_handle):
        g = goal_handle.request
        return self._serve(goal_handle, self._through_poses.Result, COMPUTE_PATH_THROUGH_POSES, list(g.goals), g)

    # ------------------------------------------------------------------ one goal
    def _serve(self, goal_handle, result_type, slot: str, poses: list, goal):
        from rgg_ros.interface.nav2_messages import nav2_code_name, result_msg

        node, received = self._node, time.perf_counter()
        request = self._legs(slot, poses, goal, received)
        first = request.legs[0] if request.legs else PlanRequest(
            source=slot, goal=None, goal_frame="", goal_stamp_ns=0, received_s=received,
            plan_id=node.next_plan_id())

        def finish(code: int, reason: str = "", path=None, nav2_name: str | None = None, report=True):
            result = result_msg(result_type, code, reason, path, time.perf_counter() - received)
            if nav2_name is not None:
                result.error_code = int(getattr(result_type, nav2_name))
            if report and code != PlanResultCode.NONE:
                node.report_unplanned(first, code, reason)
            if goal_handle.is_cancel_requested and code == PlanResultCode.CANCELED:
                goal_handle.canceled()
            elif code == PlanResultCode.NONE:
                goal_handle.succeed()
            else:
                goal_handle.abort()
                node.get_logger().warning(f"{slot} goal {first.plan_id}: "
                                          f"{nav2_code_name(result_type, result.error_code)}: {reason}")
            return result

        if not poses:
            return finish(PlanResultCode.INVALID_INPUT, "no poses to plan through (goals is empty)",
                          nav2_name="NO_VIAPOINTS_GIVEN")
        worker = node.worker
        if worker is None:
            return finish(PlanResultCode.INACTIVE, "the node is not active")
        if reason := node.pose_requests_refusal(slot):
            return finish(PlanResultCode.INVALID_INPUT, reason)
        try:
            session = node.planner_ids.session_for(goal.planner_id)
        except PlanningInputError as e:
            return finish(PlanResultCode.INVALID_PLANNER, str(e))
        except AttributeError:   # deactivated and cleaned up since the check above
            return finish(PlanResultCode.INACTIVE, "the node is not active")
        node.get_logger().info(f"{slot} goal {first.plan_id}: {len(poses)} pose(s), method {session.method}, "
                               f"start {'given' if goal.use_start else 'the current pose (odometry or TF)'}")
        job = worker.submit(slot, LegsRequest(request.legs, session))
        while not job.wait(CANCEL_POLL_S):
            if goal_handle.is_cancel_requested:
                worker.cancel(job) or worker.cancel_running(job)
        if goal_handle.is_cancel_requested:
            return finish(PlanResultCode.CANCELED, "canceled by the client")
        if job.superseded:   # its BUSY status went out when it was superseded
            return finish(PlanResultCode.BUSY, f"superseded by a newer {slot} goal before planning started",
                          report=False)
        if job.cancelled:
            return finish(PlanResultCode.INACTIVE, "the node was deactivated before the plan was made")
        if job.error is not None or job.result is None:
            return finish(PlanResultCode.UNKNOWN, f"planner failed: {type(job.error).__name__}: {clip(job.error)}")
        _, outcome, path = job.result    # its status went out on plan_result from the planning thread
        if not outcome.ok:
            return finish(outcome.code, outcome.error, report=False)
        return finish(PlanResultCode.NONE, path=path, report=False)

    def _legs(self, slot: str, poses: list, goal, received: float) -> LegsRequest | None:
        """The goal as one request per pose; the first starts at ``goal.start`` if ``use_start``,
        else at the current pose (the later ones where the previous leg ends)."""
        node = self._node
        plan_id = node.next_plan_id()
        start = start_frame = None
        start_ns = 0
        if goal.use_start:   # a pose has no velocity: the start state is at rest
            start = np.concatenate([cv.pose_xy(goal.start), np.zeros(2)])
            start_frame = goal.start.header.frame_id
            start_ns = cv.stamp_to_ns(goal.start.header.stamp) or node.get_clock().now().nanoseconds
        legs = tuple(PlanRequest(source=slot, goal=cv.pose_xy(p), goal_frame=p.header.frame_id,
                                 goal_stamp_ns=cv.stamp_to_ns(p.header.stamp), received_s=received,
                                 start=start if k == 0 else None, start_frame=start_frame or "",
                                 start_stamp_ns=start_ns, plan_id=plan_id)
                     for k, p in enumerate(poses))
        return LegsRequest(legs, None)
