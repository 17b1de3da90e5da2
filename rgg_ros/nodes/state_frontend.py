"""planner_node's front-end for a goal-less (closed-loop) task: locomotion, block stacking.

Every state received is a request of its own, in one slot where the newest wins: a labelled
Float32MultiArray on ``observation``, or with ``state_input:=joint_states`` a robot driver's
``joint_states`` (stacking: with ``block_poses`` and ``stacking_goal``, paired by stamp in
``stacking_joint_input``). A labelled state is planned once per stamp and its plan carries that
stamp. Out, built by the family's message builders (``closed_loop_outputs``):
``plan_joint_trajectory`` (the robot's joints; stacking: the gripper's commands on ``plan_attach``
first, which a simulator waits on), on ``plan`` the planned torso (locomotion) or end effector
(stacking), ``plan_attribution``, ``plan_markers``; a state that cannot be planned gets an empty
trajectory with its stamp, so the simulator knows there is none. Pose requests (``goal_pose``,
``get_plan``, the Nav2 actions) are answered INVALID_INPUT, naming where the states go.
"""
from __future__ import annotations

import time

from geometry_msgs.msg import PoseArray, PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Int32MultiArray
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.nodes.closed_loop_outputs import closed_loop_messages
from rgg_ros.nodes.frontend import JOINT_STATES_INPUT, Frontend, joint_states_refusal
from rgg_ros.nodes.planning_session import PlanRequest
from rgg_ros.nodes.pose_requests import GOAL_SLOT, goal_request
from rgg_ros.planner import PlanningInputError

OBSERVATION_SLOT = itf.OBSERVATION.name   # the worker slot of every state, whichever topic it came on
# A state's stamp goes on its plan's header, whose seconds are an int32
MAX_HEADER_STAMP_NS = 2**31 * 1_000_000_000


class StateFrontend(Frontend):
    def __init__(self, planner, state_input: str):
        """ValueError where the family has no message builders, or they read no joint_states."""
        messages = closed_loop_messages(planner.domain)
        if state_input == JOINT_STATES_INPUT and not (
                hasattr(messages, "state_from_joint_states") or hasattr(messages, "joint_input")):
            raise ValueError(joint_states_refusal(planner))
        self._messages, self._state_input = messages, state_input   # state_input: where states come from
        self._last_state_stamp: int | None = None   # each labelled state is planned once
        self._joint_input = None   # stacking from joint_states: pairs the state's halves, picks plan starts

    def _create_outputs(self) -> None:
        self._joint_trajectory = self._publisher(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY)
        if hasattr(self._messages, "attach"):     # stacking: the gripper's commands beside the arm's
            self._attach = self._publisher(JointTrajectory, itf.PLAN_ATTACH)

    def activate(self) -> str:
        # With joint_states the observations are read and ignored: a lockstep simulator starts its
        # episodes once its observation has its readers.
        from_observation = self._state_input == itf.OBSERVATION.name
        self._subscribe(Float32MultiArray, itf.OBSERVATION, self._on_state if from_observation else lambda _: None)
        self._subscribe_joint_states()
        self._subscribe(PoseStamped, itf.GOAL_POSE, self._on_goal)
        return f"active: planning from every state on {self._state_input}"

    def _subscribe_joint_states(self) -> None:
        """state_input joint_states: a robot driver's joint_states (stacking: with block_poses and
        stacking_goal, paired by stamp in ``_joint_input``)."""
        if self._state_input != JOINT_STATES_INPUT:
            return
        if not hasattr(self._messages, "joint_input"):
            self._subscribe(JointState, itf.JOINT_STATES,
                            lambda m: self._on_state(m, self._messages.state_from_joint_states))
            return
        self._joint_input = inputs = self._messages.joint_input()
        self._subscribe(JointState, itf.JOINT_STATES, lambda m: self._on_paired_state(inputs.on_joint_state(m)))
        self._subscribe(PoseArray, itf.BLOCK_POSES, lambda m: self._on_paired_state(inputs.on_block_poses(m)))
        self._subscribe(Int32MultiArray, itf.STACKING_GOAL, self._on_task_goal)

    def forget(self) -> None:
        self._last_state_stamp = None
        self._joint_input = None

    def pose_requests_refusal(self, what: str) -> str:
        return (f"{self._session.planner.domain.env} is planned from the states on '{itf.OBSERVATION.name}' "
                f"(a labelled Float32MultiArray), not from {what} poses")

    # ------------------------------------------------------------------ inputs
    def _on_goal(self, msg: PoseStamped) -> None:
        request = goal_request(msg, self._plan_id())
        if self._node.worker is not None:   # None once deactivated: a callback may still be on its way
            self._node.report_unplanned(request, itf.PlanResultCode.INVALID_INPUT,
                                        self.pose_requests_refusal(GOAL_SLOT))

    def _on_task_goal(self, msg: Int32MultiArray) -> None:
        inputs = self._joint_input
        if inputs is None:
            return
        try:
            inputs.on_goal(msg)
        except ValueError as e:
            self._node.get_logger().warning(f"{itf.STACKING_GOAL.name} refused: {e}")
            self._node.report_warning(f"{itf.STACKING_GOAL.name} refused: {e}")

    def _on_paired_state(self, state) -> None:
        """A stacking state assembled from joint_states and block_poses that starts a plan."""
        if state is None:
            return    # half a state, or one between plans: nothing to plan
        if state.refusal is not None:
            if state.stamp_ns == self._last_state_stamp:
                return
            self._last_state_stamp = state.stamp_ns
            self._refuse(self._state_request(state.stamp_ns, time.perf_counter()), state.refusal,
                         empty_plan_frame=self._settings().frame_id)
            return
        self._on_state(state.observation, read=lambda observation: observation)

    def _on_state(self, msg, read=lm.observation_from_msg) -> None:
        """A labelled state (names, stamp) is planned once per stamp and its plan carries that
        stamp; an unlabelled one is stamped now."""
        frame, received = self._settings().frame_id, time.perf_counter()
        try:
            obs = read(msg)
        except ValueError as e:
            # a JointState's header still names the state it failed for; an observation has none
            stamp = (cv.stamp_to_ns(msg.header.stamp) if hasattr(msg, "header") else 0) or self._now_ns()
            return self._refuse(self._state_request(stamp, received), str(e))
        stamp = obs.stamp_ns if obs.stamp_ns is not None else self._now_ns()
        if obs.stamp_ns is not None and stamp == self._last_state_stamp:
            return   # the same state again (a simulator waiting for its plan repeats it)
        if stamp >= MAX_HEADER_STAMP_NS:   # its plan could not carry it: a header stamp's sec is int32
            self._last_state_stamp = stamp
            return self._refuse(self._state_request(stamp, received),
                                f"observation stamp_ns={stamp} is past what a header stamp holds (int32 seconds: "
                                f"before {MAX_HEADER_STAMP_NS} ns, 2038-01-19); its plan could not carry it")
        self._last_state_stamp = stamp
        worker = self._node.worker
        if worker is None:
            return
        # a task goal the state does not hold (the conditional stacking order), where the domain takes one
        takes_goal = getattr(self._messages, "takes_goal", False)
        goal = obs.goal if obs.goal is not None and takes_goal else None
        if takes_goal and goal is None and (reason := self._missing_goal()):
            # a task that needs its goal (the order) is not planned without one
            return self._refuse(self._state_request(stamp, received, frame), reason, empty_plan_frame=frame)
        worker.submit(OBSERVATION_SLOT, PlanRequest(
            source=self._state_input, goal=goal, goal_frame=frame, goal_stamp_ns=stamp, received_s=received,
            start=obs.values, start_frame=frame, start_stamp_ns=stamp, plan_id=self._plan_id(),
            start_names=obs.names, step=obs.step, start_from_topic=True))

    def _state_request(self, stamp_ns: int, received_s: float, goal_frame: str = "") -> PlanRequest:
        """A state's request that is refused before planning: named by the state's stamp."""
        return PlanRequest(source=self._state_input, goal=None, goal_frame=goal_frame, goal_stamp_ns=stamp_ns,
                           received_s=received_s, start_stamp_ns=stamp_ns, plan_id=self._plan_id())

    def _refuse(self, request: PlanRequest, reason: str, empty_plan_frame: str | None = None) -> None:
        """INVALID_INPUT for a state; with ``empty_plan_frame``, an empty plan with its stamp first
        (the simulator then knows there is none for it)."""
        if empty_plan_frame is not None:
            self._publish_empty_plan(empty_plan_frame, request.start_stamp_ns)
        self._node.report_unplanned(request, itf.PlanResultCode.INVALID_INPUT, reason)

    def _missing_goal(self) -> str | None:
        """Why a state without a goal cannot be planned (None if it can)."""
        try:
            self._session.planner.domain.check_goal(None)
        except PlanningInputError as e:
            return str(e)
        return None

    # ------------------------------------------------------------------ planning thread
    def plan(self, request):
        outcome = self._session.solve(request, self._settings(), now_ns=self._now_ns(), tf=self._tf)
        return self._session, outcome, None

    def publish(self, job) -> None:
        session, outcome, _ = job.result
        self._node.report(session, outcome, self._publish_plan(session, outcome))

    def _publish_plan(self, session, outcome):
        """A state's plan: joint trajectory, torso or end-effector path, attribution (or, for a state
        that cannot be planned, an empty trajectory with its stamp); returns its assessment."""
        request, frame, messages = outcome.request, outcome.settings.frame_id, self._messages
        stamp = request.start_stamp_ns
        if not outcome.ok:
            self._publish_empty_plan(frame, stamp)
            assessment = session.assess(outcome)
            self._node.get_logger().error(f"plan {request.plan_id} (observation): {assessment.message}")
            return assessment
        plan = outcome.plan
        if hasattr(messages, "attach"):   # before the arm's part, which a simulator waits on
            self._attach.publish(messages.attach(plan, frame, stamp))
        self._joint_trajectory.publish(messages.trajectory(plan, frame, stamp))
        outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)   # what the simulator waited
        path = messages.path(plan, frame, stamp)   # locomotion: the torso; stacking: the end effector
        self._node.outputs.path(path)
        self._node.outputs.attribution(session, plan, lambda values, available: messages.markers(
            path, values, available))
        assessment = session.assess(outcome)
        self._node.get_logger().debug(f"plan {request.plan_id} (observation): {len(plan.states)} knots in "
                                      f"{plan.timings.get('total_ms', 0):.1f} ms; {assessment.message}")
        return assessment

    def _publish_empty_plan(self, frame: str, stamp: int) -> None:
        """No plan for the state stamped ``stamp``: the simulator (or controller) learns it by the stamp."""
        if hasattr(self._messages, "empty_attach"):
            self._attach.publish(self._messages.empty_attach(frame, stamp))
        self._joint_trajectory.publish(self._messages.empty_trajectory(frame, stamp))
