"""planner_node: diffusion plans over ROS 2, as a managed (lifecycle) node like Nav2's planner_server.

configure loads and checks the bundle, activate starts serving (subscriptions, a planning
thread), deactivate and cleanup release them; a lifecycle manager drives the transitions, or
``autostart:=true`` walks a node run on its own to active. The node keeps the lifecycle, the
parameters, the planning thread (newest request wins a single slot per source), the results on
``plan_result`` and ``/diagnostics``, TF and the topics every plan goes out on (``plan_outputs``).
What a task is planned from is its front-end's, chosen at configure from the bundle's domain, as
Nav2's planner_server hands createPlan to its plugin: ``pose_frontend`` (Maze2D: ``odom``,
``goal_pose``, ``get_plan``, Nav2's planner actions; ``plan_trajectory``) or, for a goal-less
domain (``planner.domain.closed_loop``: locomotion, stacking), ``state_frontend`` (every state on
``observation`` or ``joint_states``; ``plan_joint_trajectory``). The ``get_plan`` service
(``get_plan_service``) and the Nav2 actions (``nav2_actions``, where nav2_msgs is importable) live
as long as the node and ask the front-end whether it takes pose requests.

The node only translates: requests go to a PlanningSession on the planning thread, outcomes come
back as messages (``rgg_ros.interface.messages``, ``closed_loop_outputs``).
"""
from __future__ import annotations

import itertools
import sys

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.srv import ChangeState
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from rgg_ros.planner_factory import available_methods, make_planner, refused_beside
from rgg_ros.trusted_bundles import check_trusted, parse_trusted
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.nodes.lifecycle_guard import transition_refusal
from rgg_ros.nodes.plan_worker import Job, LatestWinsWorker
from rgg_ros.nodes import nav2_actions, tf_listener
from rgg_ros.nodes.get_plan_service import DEACTIVATED, GetPlanService
from rgg_ros.nodes.plan_outputs import PlanOutputs
from rgg_ros.nodes.planner_ids import PlannerIds
from rgg_ros.nodes.pose_frontend import ANSWERED_SLOTS, PoseFrontend
from rgg_ros.nodes.pose_requests import GET_PLAN_SLOT, GOAL_SLOT
from rgg_ros.nodes.state_frontend import OBSERVATION_SLOT, StateFrontend
from rgg_ros.nodes.planner_parameters import (PARAMETERS, PLANNER_SETTINGS, bundle_planner_defaults, coerce, flat_values,
                                              planner_config, refusal, runtime_settings)
from rgg_ros.nodes.planning_session import PlanningSession, PlanRequest, ReceiptStamps, unplanned_values
from rgg_ros.interface.spinning import spin_containing_errors
from rgg_ros.interface.qos import qos_profile
from rgg_ros.interface.tf_buffer import TransformBuffer

# the planning thread's slots, highest priority first: callers waiting on a service or action first
SLOTS = (GET_PLAN_SLOT, *nav2_actions.ACTION_SLOTS, GOAL_SLOT, OBSERVATION_SLOT)
# GetPlan and action callbacks block until their plan is done; at most two per slot do at a time
# (the request being planned and the one waiting in the slot: a newer one makes the waiting one
# BUSY at once), so six threads for the three slots beside lifecycle services, action cancels and
# topic callbacks never run out.
EXECUTOR_THREADS = 9


def frontend_for(planner, state_input: str):
    """The front-end of ``planner``'s domain, before it is configured (ValueError: refused)."""
    return (StateFrontend if planner.domain.closed_loop else PoseFrontend)(planner, state_input)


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
        self._plan_ids = itertools.count(1)
        self._receipt_stamps = ReceiptStamps()   # a GetPlan answer without a plan carries its own
        self._session: PlanningSession | None = None
        self._worker: LatestWinsWorker | None = None
        self._frontend = None    # PoseFrontend or StateFrontend, chosen at configure
        self._outputs: PlanOutputs | None = None   # the topics every plan goes out on, created at configure
        self._topic_group = MutuallyExclusiveCallbackGroup()
        self._get_plan = GetPlanService(self, self._settings)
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
            frontend = frontend_for(planner, values["state_input"])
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
        self._outputs = PlanOutputs(self)
        frontend.configure(self, self._session, self._settings, self._tf, self._topic_group)
        self._frontend = frontend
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
        frontend = self._frontend
        self._worker = LatestWinsWorker(frontend.plan, SLOTS, after=frontend.publish,
                                        on_superseded=self._on_superseded, on_error=self._on_worker_error,
                                        on_cancelled=self._on_cancelled)
        self._worker.start()
        self.get_logger().info(frontend.activate())
        self._lifecycle_status("OK", "active")
        return result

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
        frontend = self._frontend
        if frontend is not None:
            frontend.release_inputs()
        # Pending jobs and the one in planning (at its next denoising step) are cancelled: each
        # is answered INACTIVE once.
        if self._worker is not None:
            if not self._worker.stop():
                self.get_logger().warning("the planning thread did not finish its plan in time")
            self._worker = None
        if frontend is not None:
            frontend.forget()

    def _release_outputs(self) -> None:
        if self._outputs is not None:
            self._outputs.destroy()
        if self._frontend is not None:
            self._frontend.release_outputs()
        self._outputs = self._frontend = None
        self._session = None
        self._planner_ids = None

    def destroy_node(self):
        if self._nav2 is not None:
            self._nav2.destroy()
            self._nav2 = None
        if self._tf_listener is not None:
            self._tf_listener.destroy()
            self._tf_listener = None
        return super().destroy_node()

    # ------------------------------------------------------------------ for the front-end and the pose servers
    @property
    def worker(self) -> LatestWinsWorker | None:
        """The planning thread while active (None otherwise)."""
        return self._worker

    @property
    def planner_ids(self) -> PlannerIds | None:
        return self._planner_ids

    @property
    def outputs(self) -> PlanOutputs | None:
        """The topics every plan goes out on, while configured."""
        return self._outputs

    def next_plan_id(self) -> int:
        return next(self._plan_ids)

    def receipt_stamp(self) -> int:
        """The node's clock now, as a stamp no other request received gets."""
        return self._receipt_stamps.next(self.get_clock().now().nanoseconds)

    def pose_requests_refusal(self, what: str) -> str | None:
        """Why the configured bundle takes no pose requests (a closed-loop task), or None."""
        frontend = self._frontend
        return frontend.pose_requests_refusal(what) if frontend is not None else None

    def _settings(self):
        return runtime_settings(self._values())

    # ------------------------------------------------------------------ results
    def report(self, session, outcome, assessment=None) -> None:
        """The request's result on plan_result and /diagnostics."""
        a = assessment or session.assess(outcome)
        self._publish_status(a.level, a.message, a.values, session.bundle)

    def report_unplanned(self, request: PlanRequest, code: int, reason: str) -> None:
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
        self.report_unplanned(job.payload, itf.PlanResultCode.BUSY,
                              "superseded by a newer request before planning started")

    def _on_cancelled(self, job: Job) -> None:
        """A goal or state pending or in planning when the node stopped planning gets its one result;
        a GetPlan caller's is given by its own callback, which was waiting on the job."""
        if job.slot not in ANSWERED_SLOTS:   # those answer their own
            self.report_unplanned(job.payload, itf.PlanResultCode.INACTIVE, DEACTIVATED)

    def _on_worker_error(self, job: Job, error: Exception) -> None:
        self.get_logger().error(f"plan {job.payload.plan_id} failed: {type(error).__name__}: {error}")

    def report_warning(self, message: str) -> None:
        """A WARN of the node itself (not of a plan) on /diagnostics."""
        self._lifecycle_status("WARN", message)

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
