"""planner_node's ``get_plan`` service (nav_msgs/GetPlan): the caller waits for its plan.

The service lives as long as the node and answers INACTIVE while the node is not active (a service
destroyed under callbacks still answering would take the process down), INVALID_INPUT where the
configured front-end takes no pose requests (a closed-loop task), TIMEOUT after
``PLAN_SERVICE_TIMEOUT_S``. The result of every call also goes out on ``plan_result``.
"""
from __future__ import annotations

from typing import Callable

from nav_msgs.srv import GetPlan
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.qos import QoSProfile

from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.nodes.pose_requests import GET_PLAN_SLOT, get_plan_request

DEACTIVATED = "deactivated before the plan was made"
# A GetPlan caller waits at most this long for its plan (paper-setting DDPM on Maze2D-Large takes
# about 4 s on 2 CPU cores; guidance multiplies that).
PLAN_SERVICE_TIMEOUT_S = 60.0
# Requests the service's reader keeps while callbacks are busy: rclpy's default of 10 drops the
# rest of a burst unanswered; these are answered (most of them BUSY, at once).
SERVICE_QUEUE_DEPTH = 1000


class GetPlanService:
    """The service of ``node`` (a PlannerNode); ``settings()`` gives the frame of an empty answer."""

    def __init__(self, node, settings: Callable):
        self._node, self._settings = node, settings
        # reentrant: a caller's callback waits for its plan while the others are answered
        self._service = node.create_service(GetPlan, itf.GET_PLAN_SERVICE, self._on_get_plan,
                                            qos_profile=QoSProfile(depth=SERVICE_QUEUE_DEPTH),
                                            callback_group=ReentrantCallbackGroup())

    def _on_get_plan(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        node = self._node
        received_ns = node.receipt_stamp()   # an answer without a plan is stamped with it
        start_ns = cv.stamp_to_ns(request.start.header.stamp) or received_ns
        plan_request = get_plan_request(request, start_ns, node.next_plan_id(), received_ns)
        worker = node.worker
        response.plan = cv.empty_path(self._settings().frame_id, received_ns)
        if worker is None:
            node.report_unplanned(plan_request, itf.PlanResultCode.INACTIVE, "the node is not active")
            return response
        if reason := node.pose_requests_refusal(GET_PLAN_SLOT):
            node.report_unplanned(plan_request, itf.PlanResultCode.INVALID_INPUT, reason)
            return response
        job = worker.submit(GET_PLAN_SLOT, plan_request)
        if not job.wait(PLAN_SERVICE_TIMEOUT_S) and worker.cancel(job):
            node.report_unplanned(plan_request, itf.PlanResultCode.TIMEOUT, f"no plan within {PLAN_SERVICE_TIMEOUT_S} s")
        elif job.cancelled:
            node.report_unplanned(plan_request, itf.PlanResultCode.INACTIVE, DEACTIVATED)
        elif job.result is not None and job.result[2] is not None:
            response.plan = job.result[2]
        return response
