"""planner_node's front-end for a task planned from poses (Maze2D), as Nav2's planner_server is.

In: ``odom`` (the start, else TF: ``frames``), ``observation`` (a state without a header, for
tasks without odometry), ``goal_pose``; the ``get_plan`` service and the Nav2 actions hand their
requests to the same planning thread (``get_plan_service``, ``nav2_actions``). Out: ``plan``
(``PlanOutputs``), ``plan_trajectory`` (the plan with its planned velocities), ``plan_attribution``,
``plan_markers``. A goal that cannot be planned empties them: followers stop following the
previous goal's plan; a bad get_plan call or action goal only answers its caller.
"""
from __future__ import annotations

import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.nodes import nav2_actions
from rgg_ros.nodes.frontend import JOINT_STATES_INPUT, Frontend, joint_states_refusal
from rgg_ros.nodes.latest_state import LatestState, StampedState
from rgg_ros.nodes.pose_requests import GET_PLAN_SLOT, GOAL_SLOT, goal_request
from rgg_ros.nodes.through_poses import LegsRequest, plan_through

# requests whose callers wait for the answer: their result goes out before they are answered
ANSWERED_SLOTS = (GET_PLAN_SLOT, *nav2_actions.ACTION_SLOTS)


class PoseFrontend(Frontend):
    def __init__(self, planner, state_input: str):
        if state_input == JOINT_STATES_INPUT:
            raise ValueError(joint_states_refusal(planner))
        self._states = LatestState()   # the newest odometry or observation: a goal's start

    def _create_outputs(self) -> None:
        self._trajectory = self._publisher(MultiDOFJointTrajectory, itf.PLAN_TRAJECTORY)

    def activate(self) -> str:
        self._subscribe(Odometry, itf.ODOM, self._on_odom)
        self._subscribe(Float32MultiArray, itf.OBSERVATION, self._on_observation)
        self._subscribe(PoseStamped, itf.GOAL_POSE, self._on_goal)
        return "active: planning on goal_pose and get_plan"

    def forget(self) -> None:
        self._states.clear()

    def pose_requests_refusal(self, what: str) -> str | None:
        return None

    # ------------------------------------------------------------------ inputs
    def _on_odom(self, msg: Odometry) -> None:
        self._states.update(StampedState(cv.odometry_state(msg), msg.header.frame_id,
                                         cv.stamp_to_ns(msg.header.stamp), itf.ODOM.name))

    def _on_observation(self, msg: Float32MultiArray) -> None:
        # No header: the observation is taken to be in the planner's frame, measured now.
        self._states.update(StampedState(np.asarray(msg.data, dtype=np.float64), self._settings().frame_id,
                                         self._now_ns(), itf.OBSERVATION.name))

    def _on_goal(self, msg: PoseStamped) -> None:
        request = goal_request(msg, self._plan_id())
        worker = self._node.worker   # None once deactivated: a callback may still be on its way
        if worker is None:
            return
        self._node.get_logger().info(f"goal {request.plan_id}: {cv.pose_xy(msg).round(3).tolist()} in "
                                     f"{itf.clip(repr(msg.header.frame_id))}")
        worker.submit(GOAL_SLOT, request)

    # ------------------------------------------------------------------ planning thread
    def plan(self, request):
        """The Path is built here because a GetPlan caller (or an action client) gets it. An action
        goal (LegsRequest) plans with the method its planner_id names, one leg per pose."""
        now_ns = self._now_ns()
        if isinstance(request, LegsRequest):
            session = request.session
            outcome = plan_through(request, self._settings(), self._states, now_ns, cv.SIMULATOR_STEP_S, self._tf)
            request = outcome.request
        else:
            session = self._session
            outcome = session.solve(request, self._settings(), self._states, now_ns=now_ns, tf=self._tf)
        stamp = outcome.response_stamp_ns or self._now_ns()
        path = cv.plan_to_path(outcome.plan, outcome.settings.frame_id, stamp) if outcome.ok else None
        if request.source in ANSWERED_SLOTS:   # before the caller's response
            outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)
            self._node.report(session, outcome)
        return session, outcome, path

    def publish(self, job) -> None:
        session, outcome, path = job.result
        assessment = self._publish_topics(session, outcome, session.assess(outcome), path)
        if outcome.request.source == GOAL_SLOT:   # the result goes out once the plan is on its topics
            self._node.report(session, outcome, assessment)
        # get_plan and action requests: reported before their callers were answered

    def _publish_topics(self, session, outcome, assessment, path):
        """The plan (or, for a goal that cannot be planned, empty ones) on the topics; returns the
        assessment, judged again once a goal's plan is out (its request latency ends there)."""
        request, frame = outcome.request, outcome.settings.frame_id
        stamp = outcome.stamp_ns or self._now_ns()
        outputs, log = self._node.outputs, self._node.get_logger()
        if outcome.ok:
            plan = outcome.plan
            outputs.path(path)
            if request.source == GOAL_SLOT:   # a goal's request ends with its plan on the topic
                outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)
                assessment = session.assess(outcome)
            self._trajectory.publish(cv.plan_to_trajectory(plan, frame, stamp, itf.PLAN_TRAJECTORY_JOINT))
            outputs.attribution(session, plan, lambda values, available: cv.plan_markers(
                plan, values, available, frame, stamp))
            log.info(f"plan {request.plan_id} ({request.source}): {len(plan.waypoints)} poses in "
                     f"{plan.timings.get('total_ms', 0):.1f} ms; {assessment.message}")
        else:
            log.error(f"plan {request.plan_id} ({request.source}): {assessment.message}")
            if request.source == GOAL_SLOT:
                # The goal cannot be planned: followers must stop following the previous goal's plan.
                # (A bad get_plan call only answers its caller; it does not disturb followers.)
                self._trajectory.publish(cv.empty_trajectory(frame, stamp, itf.PLAN_TRAJECTORY_JOINT))
                outputs.no_plan(frame, stamp, outcome.error)
        return assessment
