"""planner_node: diffusion plans over ROS 2, as a managed (lifecycle) node like Nav2's planner_server.

configure loads and checks the bundle, activate starts serving (subscriptions, the get_plan
service, a planning thread), deactivate and cleanup release them; a lifecycle manager drives the
transitions, or ``autostart:=true`` walks a node run on its own to active. Topics: in ``odom``, ``observation``, ``goal_pose``; out ``plan`` (latched),
``plan_trajectory`` (the plan with its planned velocities), ``plan_attribution``, ``plan_markers``,
``/diagnostics``. Service ``get_plan`` (nav_msgs/GetPlan); Nav2's planner actions
``compute_path_to_pose`` and ``compute_path_through_poses`` where nav2_msgs is importable
(``nav2_actions``). A bundle of a goal-less domain
(locomotion, block stacking: ``planner.domain.closed_loop``) plans from the states received on
``observation`` instead, or with ``state_input:=joint_states`` on ``joint_states`` (stacking: with
``block_poses`` and ``stacking_goal``), and publishes ``plan_joint_trajectory`` (the robot's joints;
stacking: the gripper's commands on ``plan_attach``) and on ``plan`` the planned torso
(locomotion) or end effector (stacking).

The node only translates: requests go to a PlanningSession on the planning thread (newest goal
wins a single slot), outcomes come back as messages (``rgg_ros.interface.messages``,
``closed_loop_outputs``).
"""
from __future__ import annotations

import itertools
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, PoseStamped
from lifecycle_msgs.srv import ChangeState
from nav_msgs.msg import Odometry, Path
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.qos import QoSProfile
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Int32MultiArray
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

from rgg_ros.planner_factory import available_methods, make_planner, refused_beside
from rgg_ros.trusted_bundles import check_trusted, parse_trusted
from rgg_ros.planner import PlanningInputError
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.nodes.lifecycle_guard import transition_refusal
from rgg_ros.nodes.latest_state import LatestState, StampedState
from rgg_ros.nodes.plan_worker import Job, LatestWinsWorker
from rgg_ros.nodes import nav2_actions, tf_listener
from rgg_ros.nodes.planner_ids import PlannerIds
from rgg_ros.nodes.through_poses import LegsRequest, plan_through
from rgg_ros.nodes.closed_loop_outputs import closed_loop_messages
from rgg_ros.nodes.planner_parameters import (PARAMETERS, PLANNER_SETTINGS, bundle_planner_defaults, coerce, flat_values,
                                              planner_config, refusal, runtime_settings)
from rgg_ros.nodes.planning_session import (PlanningSession, PlanOutcome, PlanRequest, ReceiptStamps,
                                            unplanned_values)
from rgg_ros.interface.spinning import spin_containing_errors
from rgg_ros.interface.qos import qos_profile, reader_profile
from rgg_ros.interface.tf_buffer import TransformBuffer

GET_PLAN_SLOT, GOAL_SLOT = "get_plan", "goal_pose"   # worker slots, service callers first
DEACTIVATED = "deactivated before the plan was made"
# A closed-loop domain's requests: one per received state, the newest wins
OBSERVATION_SLOT = itf.OBSERVATION.name
JOINT_STATES_INPUT = itf.JOINT_STATES.name   # state_input: states from sensor_msgs/JointState
# A closed-loop request's source names the topic its state came on
STATE_SOURCES = (OBSERVATION_SLOT, JOINT_STATES_INPUT)
# A GetPlan caller waits at most this long for its plan (paper-setting DDPM on Maze2D-Large takes
# about 4 s on 2 CPU cores; guidance multiplies that).
PLAN_SERVICE_TIMEOUT_S = 60.0
# GetPlan and action callbacks block until their plan is done; at most two per slot do at a time
# (the request being planned and the one waiting in the slot: a newer one makes the waiting one
# BUSY at once), so six threads for the three slots beside lifecycle services, action cancels and
# topic callbacks never run out.
EXECUTOR_THREADS = 9
# Requests the service's reader keeps while callbacks are busy: rclpy's default of 10 drops the
# rest of a burst unanswered; these are answered (most of them BUSY, at once).
SERVICE_QUEUE_DEPTH = 1000
# A state's stamp goes on its plan's header, whose seconds are an int32
MAX_HEADER_STAMP_NS = 2**31 * 1_000_000_000


class PlannerNode(LifecycleNode):
    def __init__(self, **kwargs):
        super().__init__(itf.PLANNER_NODE_NAME, **kwargs)
        for p in PARAMETERS:
            # Dynamically typed: a value of another type (at start-up or later) reaches our checks
            # and is refused with a reason, instead of rclpy raising out of the constructor or the
            # parameter service; an integer for a double is taken as that double.
            self.declare_parameter(p.name, p.default, ParameterDescriptor(
                description=f"{p.description} ({p.type_name})", read_only=p.read_only, dynamic_typing=True,
                additional_constraints="read at configure" if p.configure_time else "read for every plan"))
        # The parameters someone gave (start-up overrides, then successful sets): the others take
        # the bundle's domain defaults at configure. rclpy keeps the start-up ones in this attribute.
        self._given = set(getattr(self, "_parameter_overrides", {}))
        self._showing = False
        self.add_pre_set_parameters_callback(self._as_declared_types)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._guard_change_state()
        self._locked = self._values()["lock_parameters"] is True
        # A plain publisher, not a lifecycle one: configure failures must be reported too.
        self._diagnostics = self.create_publisher(DiagnosticArray, itf.DIAGNOSTICS.name, qos_profile(itf.DIAGNOSTICS))
        self._results = self.create_publisher(DiagnosticStatus, itf.PLAN_RESULT.name, qos_profile(itf.PLAN_RESULT))
        threads = self._values()["torch_threads"]
        if reason := refusal("torch_threads", threads, configured=False):
            # Reported again (and configure refused) by on_configure's start-up check.
            self.get_logger().error(f"invalid parameters: {reason}; torch keeps its default threads")
        elif threads:
            import torch

            torch.set_num_threads(threads)
        self._states = LatestState()
        self._closed_loop = None   # message builders, set at configure for a goal-less domain
        self._state_input = itf.OBSERVATION.name   # where it reads its states (state_input)
        self._last_state_stamp: int | None = None             # closed loop: each labelled state is planned once
        self._joint_input = None   # stacking from joint_states: pairs the state's halves, picks plan starts
        self._plan_ids = itertools.count(1)
        self._receipt_stamps = ReceiptStamps()   # a GetPlan answer without a plan carries its own
        self._session: PlanningSession | None = None
        self._worker: LatestWinsWorker | None = None
        self._outputs = []      # lifecycle publishers, created at configure
        self._inputs = []       # subscriptions, created at activate
        self._topic_group = MutuallyExclusiveCallbackGroup()
        # The service lives as long as the node and answers INACTIVE while the node is not active:
        # a service destroyed under callbacks still answering would take the process down.
        self._service = self.create_service(GetPlan, itf.GET_PLAN_SERVICE, self._on_get_plan,
                                            qos_profile=QoSProfile(depth=SERVICE_QUEUE_DEPTH),
                                            callback_group=ReentrantCallbackGroup())
        self._planner_ids: PlannerIds | None = None   # planner_id -> session, set at configure
        # TF is read while the node lives, active or not, as tf2's listener does: static transforms
        # come once, and a node activated later must still have them.
        self._tf, self._tf_listener = None, None
        if (reason := tf_listener.unavailable_reason()) is None:
            self._tf = TransformBuffer()
            self._tf_listener = tf_listener.TfListener(self, self._tf, MutuallyExclusiveCallbackGroup())
        else:
            self.get_logger().warning(reason)
        self._nav2 = None
        if (reason := nav2_actions.unavailable_reason()) is None:
            self._nav2 = nav2_actions.Nav2PlannerActions(self)
        else:
            self.get_logger().warning(reason)

    # ------------------------------------------------------------------ parameters
    def _values(self) -> dict:
        return {p.name: coerce(p.name, self.get_parameter(p.name).value) for p in PARAMETERS}

    @staticmethod
    def _as_declared_types(params: list[Parameter]) -> list[Parameter]:
        """Before a set: an integer given for a double parameter is stored as that double."""
        return [Parameter(p.name, value=coerce(p.name, p.value)) if p.type_ == Parameter.Type.INTEGER else p
                for p in params]

    def _show_serving(self, config) -> None:
        """Set every planner parameter nobody gave to the value the configured planner runs with
        (the domain's defaults: ``bundle:=hopper-medium`` alone plans with value-guided diffuser,
        DDIM-5), so get_parameters and the logs say what runs. Not counted as given: a later
        configure with another bundle takes that bundle's defaults again."""
        shown = flat_values(config)
        updates = [Parameter(name, value=type(self.get_parameter(name).value)(shown[flat]))
                   for name, flat in PLANNER_SETTINGS.items()
                   if name not in self._given and self.get_parameter(name).value != shown[flat]]
        if updates:
            self._showing = True
            try:
                self.set_parameters(updates)
            finally:
                self._showing = False

    def _on_set_parameters(self, params) -> SetParametersResult:
        if self._showing:    # the node itself, saying what it serves (_show_serving)
            return SetParametersResult(successful=True)
        configured = self._session is not None
        for p in params:
            reason = refusal(p.name, p.value, configured, locked=self._locked)
            if reason:
                self.get_logger().warning(f"parameter refused: {reason}")
                return SetParametersResult(successful=False, reason=reason)
        self._given |= {p.name for p in params}
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ lifecycle
    def _guard_change_state(self) -> None:
        """Answer every change_state request: rclpy's handler raises for a transition the current
        state lacks, which leaves the caller without a response."""
        service = self._service_change_state
        take_transition = service.callback

        def on_change_state(request: ChangeState.Request, response: ChangeState.Response):
            _, state = self._state_machine.current_state
            available = [(t[0], t[1]) for t in self._state_machine.available_transitions]
            reason = transition_refusal(request.transition.id, request.transition.label, state, available)
            if reason is None:
                try:
                    return take_transition(request, response)
                except Exception as e:   # the state machine refused after all: still answer
                    reason = f"transition failed in state {state}: {type(e).__name__}: {e}"
            response.success = False
            self.get_logger().warning(f"change_state refused: {reason}")
            self.report_error(f"change_state refused: {reason}")
            return response

        service.callback = on_change_state

    def autostart(self) -> bool:
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            return False
        return self.trigger_activate() == TransitionCallbackReturn.SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        values = self._values()
        try:
            # Start-up values (--ros-args, parameter_overrides) never went through the set callback.
            reasons = [r for name, value in values.items() if (r := refusal(name, value, configured=False))]
            if reasons:
                raise ValueError("; ".join(reasons))
            env = values["env"] or None   # the task, where it is not the bundle's own
            trusted = parse_trusted(values["trusted_bundles"])
            check_trusted("bundle", values["bundle"], trusted)    # before a weight of it is read
            config = planner_config(values, bundle_planner_defaults(
                values["bundle"], values["method"] if "method" in self._given else None, env), self._given)
            planner = make_planner(values["bundle"], config, env=env, inference=values["inference"],
                                   device=values["device"], max_memory_mb=values["max_memory_mb"])
            for what, digest in (("gap predictor", planner.gap_bundle_id), ("value function", planner.value_bundle_id)):
                if digest is not None:    # loaded beside the bundle: refused before the node serves a plan
                    check_trusted(what, f"of {values['bundle']}", trusted, digest)
            closed_loop = closed_loop_messages(planner.domain) if planner.domain.closed_loop else None
            if values["state_input"] == JOINT_STATES_INPUT and not (
                    hasattr(closed_loop, "state_from_joint_states") or hasattr(closed_loop, "joint_input")):
                raise ValueError(f"state_input {JOINT_STATES_INPUT}: {planner.config.env} does not plan from "
                                 f"joint_states; use state_input {itf.OBSERVATION.name}")
            self._state_input = values["state_input"]
        except Exception as e:  # BundleError is a ValueError: a missing or broken bundle
            # rclpy swallows exceptions raised by transition callbacks: say what went wrong here.
            reason = str(e) if isinstance(e, ValueError) else f"{type(e).__name__}: {e}"
            self.get_logger().error(f"configure failed: {reason}")
            self._lifecycle_status("ERROR", f"configure failed: {reason}")
            return TransitionCallbackReturn.FAILURE
        self._show_serving(config)
        values = self._values()
        self._session = PlanningSession(planner, values["bundle"])
        self._planner_ids = PlannerIds(self._session, available_methods(values["bundle"]))
        self._plan_pub = self.create_lifecycle_publisher(Path, itf.PLAN.name, qos_profile(itf.PLAN))
        self._attribution_pub = self.create_lifecycle_publisher(
            Float32MultiArray, itf.PLAN_ATTRIBUTION.name, qos_profile(itf.PLAN_ATTRIBUTION))
        self._markers_pub = self.create_lifecycle_publisher(
            MarkerArray, itf.PLAN_MARKERS.name, qos_profile(itf.PLAN_MARKERS))
        self._trajectory_pub = self.create_lifecycle_publisher(
            MultiDOFJointTrajectory, itf.PLAN_TRAJECTORY.name, qos_profile(itf.PLAN_TRAJECTORY))
        self._outputs = [self._plan_pub, self._attribution_pub, self._markers_pub, self._trajectory_pub]
        self._closed_loop = closed_loop
        if closed_loop is not None:
            self._joint_trajectory_pub = self.create_lifecycle_publisher(
                JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, qos_profile(itf.PLAN_JOINT_TRAJECTORY))
            self._outputs.append(self._joint_trajectory_pub)
            if hasattr(closed_loop, "attach"):     # stacking: the gripper's commands beside the arm's
                self._attach_pub = self.create_lifecycle_publisher(
                    JointTrajectory, itf.PLAN_ATTACH.name, qos_profile(itf.PLAN_ATTACH))
                self._outputs.append(self._attach_pub)
        c = planner.config
        message = (f"configured: bundle {values['bundle']} ({c.env}, {c.knots} knots x stride {c.stride}, "
                   f"sha256 {planner.bundle_id[:12]}), method {values['method']} (available: "
                   f"{', '.join(available_methods(values['bundle']))}), sampler {planner.sampler.sampler}"
                   f"{'-' + str(planner.sampler.n_steps) if planner.sampler.n_steps else ''}, device {planner.device}, "
                   f"memory estimate {planner.memory_budget.estimate().total_mb:,.0f} MB of max_memory_mb "
                   f"{planner.memory_budget.limit_mb:,.0f}")
        refused = refused_beside(values["bundle"])
        if refused:
            message += "; " + "; ".join(refused)
            self.get_logger().warning(message)
        else:
            self.get_logger().info(message)
        self._lifecycle_status("WARN" if refused else "OK", message)
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = super().on_activate(state)   # enables the lifecycle publishers first
        self._worker = LatestWinsWorker(self._plan_request,
                                        (GET_PLAN_SLOT, *nav2_actions.ACTION_SLOTS, GOAL_SLOT, OBSERVATION_SLOT),
                                        after=self._publish,
                                        on_superseded=self._on_superseded, on_error=self._on_worker_error,
                                        on_cancelled=self._on_cancelled)
        self._worker.start()
        self._inputs = [
            self.create_subscription(Odometry, itf.ODOM.name, self._on_odom, reader_profile(itf.ODOM),
                                     callback_group=self._topic_group),
            self.create_subscription(Float32MultiArray, itf.OBSERVATION.name, self._on_observation,
                                     reader_profile(itf.OBSERVATION), callback_group=self._topic_group),
            *self._joint_state_inputs(),
            self.create_subscription(PoseStamped, itf.GOAL_POSE.name, self._on_goal, reader_profile(itf.GOAL_POSE),
                                     callback_group=self._topic_group),
        ]
        self.get_logger().info(f"active: planning from every state on {self._state_input}" if self._closed_loop
                               else "active: planning on goal_pose and get_plan")
        self._lifecycle_status("OK", "active")
        return result

    def _joint_state_inputs(self) -> list:
        """state_input joint_states: a robot driver's joint_states (stacking: with block_poses and
        stacking_goal, paired by stamp in ``_joint_input``)."""
        if self._closed_loop is None or self._state_input != JOINT_STATES_INPUT:
            return []
        if not hasattr(self._closed_loop, "joint_input"):
            return [self.create_subscription(JointState, itf.JOINT_STATES.name, self._on_joint_states,
                                             reader_profile(itf.JOINT_STATES), callback_group=self._topic_group)]
        self._joint_input = self._closed_loop.joint_input()
        inputs = self._joint_input
        return [
            self.create_subscription(JointState, itf.JOINT_STATES.name,
                                     lambda m: self._on_paired_state(inputs.on_joint_state(m)),
                                     reader_profile(itf.JOINT_STATES), callback_group=self._topic_group),
            self.create_subscription(PoseArray, itf.BLOCK_POSES.name,
                                     lambda m: self._on_paired_state(inputs.on_block_poses(m)),
                                     reader_profile(itf.BLOCK_POSES), callback_group=self._topic_group),
            self.create_subscription(Int32MultiArray, itf.STACKING_GOAL.name, self._on_task_goal,
                                     reader_profile(itf.STACKING_GOAL), callback_group=self._topic_group),
        ]

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_inputs()
        self._lifecycle_status("OK", "inactive")
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_outputs()
        return super().on_cleanup(state)

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._release_inputs()
        self._release_outputs()
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.release()
        self._lifecycle_status("ERROR", f"error in state {state.label}: released the planner")
        return TransitionCallbackReturn.SUCCESS

    def release(self) -> None:
        """Stop the planning thread and drop every entity (for main's finally and tests)."""
        self._release_inputs()
        self._release_outputs()

    def _release_inputs(self) -> None:
        for entity in self._inputs:
            self.destroy_subscription(entity)
        self._inputs = []
        # Pending jobs and the one in planning (at its next denoising step) are cancelled: each
        # is answered INACTIVE once.
        if self._worker is not None:
            if not self._worker.stop():
                self.get_logger().warning("the planning thread did not finish its plan in time")
            self._worker = None
        self._states.clear()
        self._last_state_stamp = None
        self._joint_input = None

    def _release_outputs(self) -> None:
        for pub in self._outputs:
            self.destroy_lifecycle_publisher(pub)
        self._outputs = []
        self._session = None
        self._planner_ids = None
        self._closed_loop = None

    def destroy_node(self):
        if self._nav2 is not None:
            self._nav2.destroy()
            self._nav2 = None
        if self._tf_listener is not None:
            self._tf_listener.destroy()
            self._tf_listener = None
        return super().destroy_node()

    # ------------------------------------------------------------------ for the action servers
    @property
    def worker(self) -> LatestWinsWorker | None:
        """The planning thread while active (None otherwise)."""
        return self._worker

    @property
    def planner_ids(self) -> PlannerIds | None:
        return self._planner_ids

    def next_plan_id(self) -> int:
        return next(self._plan_ids)

    def pose_requests_refusal(self, what: str) -> str | None:
        """Why this bundle takes no pose requests (a closed-loop task), or None."""
        return self._no_pose_requests(what) if self._closed_loop is not None else None

    def report_unplanned(self, request, code: int, reason: str) -> None:
        self._report_unplanned(request, code, reason)

    # ------------------------------------------------------------------ inputs
    def _on_odom(self, msg: Odometry) -> None:
        self._states.update(StampedState(cv.odometry_state(msg), msg.header.frame_id,
                                         cv.stamp_to_ns(msg.header.stamp), itf.ODOM.name))

    def _on_observation(self, msg: Float32MultiArray) -> None:
        if self._closed_loop is not None:
            if self._state_input == itf.OBSERVATION.name:
                self._on_closed_loop_state(msg)
            return
        # No header: the observation is taken to be in the planner's frame, measured now.
        self._states.update(StampedState(np.asarray(msg.data, dtype=np.float64), self._settings().frame_id,
                                         self.get_clock().now().nanoseconds, itf.OBSERVATION.name))

    def _on_joint_states(self, msg: JointState) -> None:
        self._on_closed_loop_state(msg, self._closed_loop.state_from_joint_states)

    def _on_task_goal(self, msg: Int32MultiArray) -> None:
        inputs = self._joint_input
        if inputs is None:
            return
        try:
            inputs.on_goal(msg)
        except ValueError as e:
            self.get_logger().warning(f"{itf.STACKING_GOAL.name} refused: {e}")
            self._lifecycle_status("WARN", f"{itf.STACKING_GOAL.name} refused: {e}")

    def _on_paired_state(self, state) -> None:
        """A stacking state assembled from joint_states and block_poses that starts a plan."""
        if state is None:
            return    # half a state, or one between plans: nothing to plan
        if state.refusal is not None:
            if state.stamp_ns == self._last_state_stamp:
                return
            self._last_state_stamp = state.stamp_ns
            request = PlanRequest(source=self._state_input, goal=None, goal_frame="", goal_stamp_ns=state.stamp_ns,
                                  received_s=time.perf_counter(), start_stamp_ns=state.stamp_ns,
                                  plan_id=next(self._plan_ids))
            self._publish_empty_plan(self._settings().frame_id, state.stamp_ns)
            self._report_unplanned(request, itf.PlanResultCode.INVALID_INPUT, state.refusal)
            return
        self._on_closed_loop_state(state.observation, read=lambda observation: observation)

    def _publish_empty_plan(self, frame: str, stamp: int) -> None:
        """No plan for the state stamped ``stamp``: the simulator (or controller) learns it by the stamp."""
        if hasattr(self._closed_loop, "empty_attach"):
            self._attach_pub.publish(self._closed_loop.empty_attach(frame, stamp))
        self._joint_trajectory_pub.publish(self._closed_loop.empty_trajectory(frame, stamp))

    def _on_closed_loop_state(self, msg, read=lm.observation_from_msg) -> None:
        """A goal-less domain: the state is a request of its own. A labelled state (names, stamp)
        is planned once per stamp and its plan carries that stamp; an unlabelled one is stamped now."""
        frame, received = self._settings().frame_id, time.perf_counter()
        try:
            obs = read(msg)
        except ValueError as e:
            # a JointState's header still names the state it failed for; an observation has none
            stamp = cv.stamp_to_ns(msg.header.stamp) if hasattr(msg, "header") else 0
            stamp = stamp or self.get_clock().now().nanoseconds
            request = PlanRequest(source=self._state_input, goal=None, goal_frame="", goal_stamp_ns=stamp,
                                  received_s=received, start_stamp_ns=stamp, plan_id=next(self._plan_ids))
            self._report_unplanned(request, itf.PlanResultCode.INVALID_INPUT, str(e))
            return
        stamp = obs.stamp_ns if obs.stamp_ns is not None else self.get_clock().now().nanoseconds
        if obs.stamp_ns is not None and stamp == self._last_state_stamp:
            return   # the same state again (a simulator waiting for its plan repeats it)
        if stamp >= MAX_HEADER_STAMP_NS:   # its plan could not carry it: a header stamp's sec is int32
            self._last_state_stamp = stamp
            request = PlanRequest(source=self._state_input, goal=None, goal_frame="", goal_stamp_ns=stamp,
                                  received_s=received, start_stamp_ns=stamp, plan_id=next(self._plan_ids))
            self._report_unplanned(request, itf.PlanResultCode.INVALID_INPUT,
                                   f"observation stamp_ns={stamp} is past what a header stamp holds (int32 seconds: "
                                   f"before {MAX_HEADER_STAMP_NS} ns, 2038-01-19); its plan could not carry it")
            return
        self._last_state_stamp = stamp
        self._states.update(StampedState(obs.values, frame, stamp, itf.OBSERVATION.name))
        worker = self._worker
        if worker is None:
            return
        # a task goal the state does not hold (the conditional stacking order), where the domain takes one
        takes_goal = getattr(self._closed_loop, "takes_goal", False)
        goal = obs.goal if obs.goal is not None and takes_goal else None
        if takes_goal and goal is None and (reason := self._missing_goal(self._session)):
            # a task that needs its goal (the order) is not planned without one
            request = PlanRequest(source=self._state_input, goal=None, goal_frame=frame, goal_stamp_ns=stamp,
                                  received_s=received, start_stamp_ns=stamp, plan_id=next(self._plan_ids))
            self._publish_empty_plan(frame, stamp)
            self._report_unplanned(request, itf.PlanResultCode.INVALID_INPUT, reason)
            return
        worker.submit(OBSERVATION_SLOT, PlanRequest(
            source=self._state_input, goal=goal, goal_frame=frame, goal_stamp_ns=stamp, received_s=received,
            start=obs.values, start_frame=frame, start_stamp_ns=stamp, plan_id=next(self._plan_ids),
            start_names=obs.names, step=obs.step, start_from_topic=True))

    def _on_goal(self, msg: PoseStamped) -> None:
        request = PlanRequest(source=GOAL_SLOT, goal=cv.pose_xy(msg), goal_frame=msg.header.frame_id,
                              goal_stamp_ns=cv.stamp_to_ns(msg.header.stamp), received_s=time.perf_counter(),
                              plan_id=next(self._plan_ids))
        worker = self._worker   # None once deactivated: a callback may still be on its way
        if worker is None:
            return
        if self._closed_loop is not None:
            return self._report_unplanned(request, itf.PlanResultCode.INVALID_INPUT, self._no_pose_requests("goal_pose"))
        self.get_logger().info(f"goal {request.plan_id}: {cv.pose_xy(msg).round(3).tolist()} in "
                               f"{itf.clip(repr(msg.header.frame_id))}")
        worker.submit(GOAL_SLOT, request)

    def _on_get_plan(self, request: GetPlan.Request, response: GetPlan.Response) -> GetPlan.Response:
        received_ns = self._receipt_stamps.next(self.get_clock().now().nanoseconds)
        start_ns = cv.stamp_to_ns(request.start.header.stamp) or received_ns
        # A pose has no velocity: the start state is at rest. An unset start (every field its
        # default) asks for the current pose: the newest odometry, or TF.
        given = not cv.is_unset_pose(request.start)
        start = np.concatenate([cv.pose_xy(request.start), np.zeros(2)]) if given else None
        plan_request = PlanRequest(
            source=GET_PLAN_SLOT, goal=cv.pose_xy(request.goal), goal_frame=request.goal.header.frame_id,
            goal_stamp_ns=cv.stamp_to_ns(request.goal.header.stamp), received_s=time.perf_counter(),
            start=start, start_frame=request.start.header.frame_id if given else "",
            start_stamp_ns=start_ns if given else 0, plan_id=next(self._plan_ids), tolerance=request.tolerance,
            received_stamp_ns=received_ns)
        worker = self._worker
        response.plan = cv.empty_path(self._settings().frame_id, received_ns)
        if worker is None:
            self._report_unplanned(plan_request, itf.PlanResultCode.INACTIVE, "the node is not active")
            return response
        if self._closed_loop is not None:
            self._report_unplanned(plan_request, itf.PlanResultCode.INVALID_INPUT, self._no_pose_requests("get_plan"))
            return response
        job = worker.submit(GET_PLAN_SLOT, plan_request)
        if not job.wait(PLAN_SERVICE_TIMEOUT_S) and worker.cancel(job):
            self._report_unplanned(plan_request, itf.PlanResultCode.TIMEOUT,
                                   f"no plan within {PLAN_SERVICE_TIMEOUT_S} s")
        elif job.cancelled:
            self._report_unplanned(plan_request, itf.PlanResultCode.INACTIVE, DEACTIVATED)
        elif job.result is not None and job.result[2] is not None:
            response.plan = job.result[2]
        return response

    @staticmethod
    def _missing_goal(session) -> str | None:
        """Why a state without a goal cannot be planned by ``session`` (None if it can)."""
        if session is None:
            return None
        try:
            session.planner.domain.check_goal(None)
        except PlanningInputError as e:
            return str(e)
        return None

    def _no_pose_requests(self, what: str) -> str:
        session = self._session
        env = session.planner.domain.env if session is not None else "this bundle's task"
        return (f"{env} is planned from the states on '{itf.OBSERVATION.name}' (a labelled Float32MultiArray), "
                f"not from {what} poses")

    # ------------------------------------------------------------------ planning thread
    def _settings(self):
        return runtime_settings(self._values())

    def _plan_request(self, request: PlanRequest | LegsRequest) -> tuple[PlanningSession, PlanOutcome, Path | None]:
        """Plan (on the planning thread); the Path is built here because a GetPlan caller (or an
        action client) gets it. An action goal (LegsRequest) plans with the method its planner_id
        names, one leg per pose."""
        now_ns = self.get_clock().now().nanoseconds
        if isinstance(request, LegsRequest):
            session = request.session
            outcome = plan_through(request, self._settings(), self._states, now_ns, cv.SIMULATOR_STEP_S, self._tf)
            request = outcome.request
        else:
            session = self._session
            outcome = session.solve(request, self._settings(), self._states, now_ns=now_ns, tf=self._tf)
        stamp = outcome.response_stamp_ns or self.get_clock().now().nanoseconds
        path = None
        if outcome.ok and request.source not in STATE_SOURCES:
            path = cv.plan_to_path(outcome.plan, outcome.settings.frame_id, stamp)
        if request.source in (GET_PLAN_SLOT, *nav2_actions.ACTION_SLOTS):   # before the caller's response
            outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)
            self._report(session, outcome)
        return session, outcome, path

    def _publish(self, job: Job) -> None:
        """After the job is done (a GetPlan caller is already answered): topics and diagnostics."""
        session, outcome, path = job.result
        request = outcome.request
        if request.source in STATE_SOURCES:
            return self._report(session, outcome, self._publish_closed_loop(session, outcome))
        assessment = session.assess(outcome)
        assessment = self._publish_topics(session, outcome, assessment, path)
        if request.source == GOAL_SLOT:      # the result goes out once the plan is on its topics
            self._report(session, outcome, assessment)
        # get_plan and action requests: reported before their callers were answered

    def _publish_topics(self, session, outcome, assessment, path):
        """The plan (or, for a goal that cannot be planned, empty ones) on the topics; returns the
        assessment, judged again once a goal's plan is out (its request latency ends there)."""
        request, frame = outcome.request, outcome.settings.frame_id
        stamp = outcome.stamp_ns or self.get_clock().now().nanoseconds
        if outcome.ok:
            plan = outcome.plan
            values, available = cv.plan_attribution(plan)
            label = cv.attribution_label(plan.method, session.planner.guidance.attribution, plan.stride, available)
            self._plan_pub.publish(path)
            if request.source == GOAL_SLOT:   # a goal's request ends with its plan on the topic
                outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)
                assessment = session.assess(outcome)
            self._trajectory_pub.publish(cv.plan_to_trajectory(plan, frame, stamp, itf.PLAN_TRAJECTORY_JOINT))
            self._attribution_pub.publish(cv.attribution_to_msg(values, label))
            self._markers_pub.publish(cv.plan_markers(plan, values, available, frame, stamp))
            self.get_logger().info(f"plan {request.plan_id} ({request.source}): {len(plan.waypoints)} poses in "
                                   f"{plan.timings.get('total_ms', 0):.1f} ms; {assessment.message}")
        else:
            self.get_logger().error(f"plan {request.plan_id} ({request.source}): {assessment.message}")
            if request.source == GOAL_SLOT:
                # The goal cannot be planned: followers must stop following the previous goal's plan.
                # (A bad get_plan call only answers its caller; it does not disturb followers.)
                self._trajectory_pub.publish(cv.empty_trajectory(frame, stamp, itf.PLAN_TRAJECTORY_JOINT))
                self._plan_pub.publish(cv.empty_path(frame, stamp))
                self._attribution_pub.publish(cv.attribution_to_msg([], f"no plan: {outcome.error}"))
                self._markers_pub.publish(cv.clear_markers(frame, stamp))
        return assessment

    def _publish_closed_loop(self, session, outcome):
        """A state's plan: joint trajectory, torso path, attribution (or, for a state that cannot be
        planned, an empty trajectory with its stamp: the simulator then knows there is none)."""
        request, frame, messages = outcome.request, outcome.settings.frame_id, self._closed_loop
        stamp = request.start_stamp_ns
        if not outcome.ok:
            self._publish_empty_plan(frame, stamp)
            assessment = session.assess(outcome)
            self.get_logger().error(f"plan {request.plan_id} (observation): {assessment.message}")
            return assessment
        plan = outcome.plan
        if hasattr(messages, "attach"):   # before the arm's part, which a simulator waits on
            self._attach_pub.publish(messages.attach(plan, frame, stamp))
        self._joint_trajectory_pub.publish(messages.trajectory(plan, frame, stamp))
        outcome.request_ms = 1e3 * (time.perf_counter() - request.received_s)   # what the simulator waited
        path = messages.path(plan, frame, stamp)   # locomotion: the torso; stacking: the end effector
        self._plan_pub.publish(path)
        values, available = cv.plan_attribution(plan)
        label = cv.attribution_label(plan.method, session.planner.guidance.attribution, plan.stride, available)
        self._attribution_pub.publish(cv.attribution_to_msg(values, label))
        self._markers_pub.publish(messages.markers(path, values, available))
        assessment = session.assess(outcome)
        self.get_logger().debug(f"plan {request.plan_id} (observation): {len(plan.states)} knots in "
                                f"{plan.timings.get('total_ms', 0):.1f} ms; {assessment.message}")
        return assessment

    def _report(self, session, outcome, assessment=None) -> None:
        """The request's result on plan_result and /diagnostics."""
        a = assessment or session.assess(outcome)
        self._publish_status(a.level, a.message, a.values, session.bundle)

    def _report_unplanned(self, request: PlanRequest, code: int, reason: str) -> None:
        """The result of a request that was never planned (busy, inactive, timed out)."""
        values = unplanned_values(request, code, reason)
        self.get_logger().warning(f"{request.source} request {request.plan_id}: {reason}")
        self._publish_status("ERROR", f"no plan: {reason}", values, str(self.get_parameter("bundle").value))

    def _publish_status(self, level: str, message: str, values: dict, bundle: str) -> None:
        now = self.get_clock().now().nanoseconds
        array = cv.diagnostics_msg(itf.PLAN_STATUS_NAME, bundle, level, message, values, now)
        self._results.publish(array.status[0])
        self._diagnostics.publish(array)

    def _on_superseded(self, job: Job) -> None:
        self._report_unplanned(job.payload, itf.PlanResultCode.BUSY,
                               "superseded by a newer request before planning started")

    def _on_cancelled(self, job: Job) -> None:
        """A goal or state pending or in planning when the node stopped planning gets its one result;
        a GetPlan caller's is given by its own callback, which was waiting on the job."""
        if job.slot not in (GET_PLAN_SLOT, *nav2_actions.ACTION_SLOTS):   # those answer their own
            self._report_unplanned(job.payload, itf.PlanResultCode.INACTIVE, DEACTIVATED)

    def _on_worker_error(self, job: Job, error: Exception) -> None:
        self.get_logger().error(f"plan {job.payload.plan_id} failed: {type(error).__name__}: {error}")

    def report_error(self, message: str) -> None:
        try:
            self._lifecycle_status("ERROR", message)
        except Exception:   # reporting must not fail the spin loop
            pass

    def _lifecycle_status(self, level: str, message: str) -> None:
        values = {k: self.get_parameter(k).value for k in ("bundle", "method", "sampler", "n_steps")}
        self._diagnostics.publish(cv.diagnostics_msg(itf.PLANNER_STATUS_NAME, str(values["bundle"]), level,
                                                     message, values, self.get_clock().now().nanoseconds))


def main(args=None) -> int:
    rclpy.init(args=args)
    try:
        node = PlannerNode()
    except (ValueError, TypeError) as e:   # a start-up parameter of the wrong type: one clear line
        rclpy.logging.get_logger(itf.PLANNER_NODE_NAME).error(f"invalid parameters: {e}")
        rclpy.try_shutdown()
        return 2
    executor = MultiThreadedExecutor(num_threads=EXECUTOR_THREADS)
    executor.add_node(node)
    try:
        if not node.get_parameter("autostart").value:
            node.get_logger().info("unconfigured: waiting for a lifecycle manager to configure and activate it "
                                   "(autostart:=true walks a node run on its own to active)")
        elif not node.autostart():
            node.get_logger().error("autostart: the node stays unconfigured; fix the parameters and configure it")
        spin_containing_errors(executor, node, report=node.report_error)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            node.release()
            executor.shutdown()
            node.destroy_node()
        except KeyboardInterrupt:   # a second Ctrl-C while stopping: end now, without a traceback
            pass
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
