"""What the locomotion and the block-stacking sides of sim_bridge_node share: a simulator that
publishes a state, holds its clock until the plan stamped with that state arrives on
``plan_joint_trajectory``, and says on /diagnostics what became of each plan, step and episode.

``LockstepBridge`` owns the node's publishers, the plan subscription (taken serialized), the
reset service and the simulator thread; a side builds its simulator and says how a plan becomes
actions (``_decide``), how an episode runs (``_run_episode``) and how it is summed up
(``_episode_summary``).
"""
from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import (MalformedMessage, cdr_header_stamp_ns, cdr_sequence_length, deserialize_plan,
                                       diagnostics_msg)
from rgg_ros.interface.qos import qos_profile, reader_profile
from sim_bridge.bridge_config import BridgeConfig
from sim_bridge.episode_loop import EpisodeLoop
from sim_bridge.nodes.clock_publisher import ClockPublisher
from sim_bridge.plan_follower import InvalidPlan

# While a step waits for its plan, its state goes out again this often: the planner reads states
# best-effort and may have lost it (it plans each stamp once, so a repeat costs no plan).
REPUBLISH_S = 0.25
THREAD_JOIN_TIMEOUT_S = 5.0
# joint_names come before the points in a JointTrajectory: one sequence of strings to skip.
STRINGS_BEFORE_POINTS = 1


@dataclass(frozen=True)
class Decision:
    """What a step got: an action to apply, or None (no plan for this state: a zero action)."""

    action: np.ndarray | None
    note: str
    level: str = "OK"      # how the plan is reported: OK (applied as planned) only by REPORTS_APPLIED_PLANS


class PlanMailbox:
    """The plan for the state the simulator waits on; callbacks post, the simulator thread takes."""

    def __init__(self):
        self._cond = threading.Condition()
        self._awaited: int | None = None
        self._decision: Decision | None = None

    def await_stamp(self, stamp_ns: int) -> None:
        with self._cond:
            self._awaited, self._decision = stamp_ns, None

    def awaited(self) -> int | None:
        with self._cond:
            return self._awaited

    def post(self, stamp_ns: int, decision: Decision) -> bool:
        """False if the simulator no longer waits on this stamp (the plan came too late)."""
        with self._cond:
            if stamp_ns != self._awaited or self._decision is not None:
                return False
            self._decision = decision
            self._cond.notify_all()
            return True

    def take(self, timeout_s: float) -> Decision | None:
        with self._cond:
            self._cond.wait_for(lambda: self._decision is not None, timeout_s)
            decision, self._decision = self._decision, None
            if decision is not None:
                self._awaited = None
            return decision

    def give_up(self) -> None:
        with self._cond:
            self._awaited = None


class LockstepBridge:
    """A simulator on ``node`` (the node's publishers, subscription, service, thread). A subclass
    builds its simulator and sets ``max_points`` before calling ``__init__``."""

    max_points: int                 # a longer plan is refused before it is deserialized
    # Whether a plan applied as planned goes on /diagnostics too, not only what went wrong.
    REPORTS_APPLIED_PLANS = False
    LATE_PLAN_NOTE = "ignored: the simulator stopped waiting for it"
    # The topic a status of an executed plan names (a plan in two parts names both)
    PLAN_TOPICS = itf.PLAN_JOINT_TRAJECTORY.name

    def __init__(self, node, config: BridgeConfig, control_dt: float, state_publishers: tuple = ()):
        """``control_dt``: the simulator's step (s), the unit of its clock; ``state_publishers``:
        (publisher, topic) the side publishes its state on besides observation and joint_states;
        the episodes wait for their readers too."""
        self.node, self.config = node, config
        # Every stamp is simulated time, on /clock: one control step apart, still while a step waits.
        self.clock = ClockPublisher(node, control_dt)
        self._mailbox = PlanMailbox()
        self._record = None             # the running episode's record (refused_plans is counted here)
        self._observation_pub = node.create_publisher(Float32MultiArray, itf.OBSERVATION.name,
                                                      qos_profile(itf.OBSERVATION))
        self._joint_pub = node.create_publisher(JointState, itf.JOINT_STATES.name, qos_profile(itf.JOINT_STATES))
        self._episode_pub = node.create_publisher(String, itf.EPISODE.name, qos_profile(itf.EPISODE))
        self._diagnostics = node.create_publisher(DiagnosticArray, itf.DIAGNOSTICS.name, qos_profile(itf.DIAGNOSTICS))
        self._awaited_readers = ((self._observation_pub, itf.OBSERVATION.name),
                                 (self._joint_pub, itf.JOINT_STATES.name), *state_publishers,
                                 (self._episode_pub, itf.EPISODE.name), (self._diagnostics, itf.DIAGNOSTICS.name))
        # Taken serialized: the point count is bounded before the message is turned into Python.
        node.create_subscription(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, self._on_plan,
                                 reader_profile(itf.PLAN_JOINT_TRAJECTORY), raw=True)
        self._stop = threading.Event()
        self._reset = threading.Event()
        self._episodes = EpisodeLoop(config.episodes, self._run_episode, self._report_episode, node.get_logger(),
                                     self._stop, self._reset, alive=lambda: rclpy.ok(context=node.context),
                                     on_done=node.episodes_done_callback())
        node.create_service(Trigger, itf.RESET_SERVICE, self._episodes.on_reset)
        self._thread = threading.Thread(target=self._episodes.run, name="simulator", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(THREAD_JOIN_TIMEOUT_S)
        self._close_simulator()

    # ------------------------------------------------------------------ what a side says
    def _close_simulator(self) -> None:
        raise NotImplementedError

    def _decide(self, plan: lm.TrajectoryArrays) -> Decision | None:
        """What the awaited state gets from this plan; InvalidPlan if the plan fails the checks;
        None while the plan waits for a part that comes on another topic (stacking: its attach values)."""
        raise NotImplementedError

    def _run_episode(self, index: int):
        """One episode's record; None if it was abandoned (reset or shutdown)."""
        raise NotImplementedError

    def _episode_summary(self, record) -> tuple[str, str]:
        """(level, message) of the episode's status on /diagnostics."""
        raise NotImplementedError

    # ------------------------------------------------------------------ callbacks (executor thread)
    def _on_plan(self, raw: bytes) -> None:
        self._take_plan_part(raw, itf.PLAN_JOINT_TRAJECTORY.name, self._decide)

    def _take_plan_part(self, raw: bytes, topic: str, decide) -> None:
        """A serialized JointTrajectory on ``topic``: bounded, matched to the awaited stamp, then
        ``decide(arrays)`` (a Decision to post, or None while another part is awaited)."""
        stamp = points = -1          # unknown until the message reads
        awaited = self._mailbox.awaited()
        level, outcome = "ERROR", ""
        try:
            stamp, points = cdr_header_stamp_ns(raw), cdr_sequence_length(raw, STRINGS_BEFORE_POINTS)
            if points > self.max_points:   # refused before it costs any time or memory
                raise InvalidPlan(f"{points} points, more than {self.max_points}")
            if stamp != awaited:
                level, outcome = "WARN", (f"ignored: planned from state {stamp}, the simulator waits on "
                                          f"{awaited if awaited is not None else 'no state'}")
            else:
                decision = decide(lm.joint_trajectory_arrays(deserialize_plan(raw, JointTrajectory)))
                if decision is None:
                    return
                level, outcome = self._post(stamp, decision)
                topic = self.PLAN_TOPICS
        except (InvalidPlan, MalformedMessage) as e:
            outcome = f"refused: {e}"
            if self._record is not None:
                self._record.refused_plans += 1
        if level != "OK" or self.REPORTS_APPLIED_PLANS:
            self._report_plan(level, stamp, points, outcome, topic)

    def _post(self, stamp: int, decision: Decision) -> tuple[str, str]:
        """The decision to the waiting simulator: (level, note) of how the plan is reported."""
        if not self._mailbox.post(stamp, decision):
            return "WARN", self.LATE_PLAN_NOTE
        return decision.level, decision.note

    def _report_plan(self, level: str, stamp: int, points: int, outcome: str,
                     topic: str = itf.PLAN_JOINT_TRAJECTORY.name) -> None:
        text = f"{topic} with {points} points: {outcome}"
        if level == "ERROR":   # one logger call per severity: rclpy refuses a call site that changes it
            self.node.get_logger().error(text)
        elif level == "WARN":
            self.node.get_logger().warning(text)
        else:
            self.node.get_logger().info(text)
        values = {itf.FollowKeys.TOPIC: topic, itf.FollowKeys.PLAN_STAMP: stamp,
                  itf.FollowKeys.POINTS: points, itf.FollowKeys.OUTCOME: outcome}
        self._diagnostics.publish(diagnostics_msg(itf.FOLLOW_STATUS_NAME, self.config.env, level, text, values,
                                                  self._now_ns()))

    # ------------------------------------------------------------------ simulator thread
    def _now_ns(self) -> int:
        return self.clock.now_ns

    def _wait_for_plan(self, stamp: int, msg: Float32MultiArray, timeout_s: float) -> Decision | None:
        self._mailbox.await_stamp(stamp)
        deadline = time.monotonic() + timeout_s
        while not self._stop.is_set() and not self._reset.is_set():
            left = deadline - time.monotonic()
            if left <= 0:
                self._mailbox.give_up()
                return None
            decision = self._mailbox.take(min(REPUBLISH_S, left))
            if decision is not None:
                return decision
            self._republish_state(msg)
        return None

    def _republish_state(self, msg: Float32MultiArray) -> None:
        """The awaited state again, for a planner that lost it (it plans each stamp once)."""
        self._observation_pub.publish(msg)

    def _wait_for_subscribers(self) -> bool:
        publishers = [pub for pub, _ in self._awaited_readers]
        names = [topic for _, topic in self._awaited_readers]
        return self._episodes.wait_for_subscribers(publishers, self.config.min_subscribers,
                                                   ", ".join(names[:-1]) + " and " + names[-1])

    def _report_step(self, step: int, stamp: int, what: str) -> None:
        text = f"step {step}: {what}"
        self.node.get_logger().warning(text)
        values = {"step": step, "state_stamp": stamp, "outcome": what}
        self._diagnostics.publish(diagnostics_msg(itf.STEP_STATUS_NAME, self.config.env, "WARN", text, values,
                                                  self._now_ns()))

    def _report_episode(self, record) -> None:
        result = record.to_dict()
        self._episode_pub.publish(String(data=json.dumps(result)))
        level, message = self._episode_summary(record)
        self._diagnostics.publish(diagnostics_msg(itf.EPISODE_STATUS_NAME, record.env, level, message, result,
                                                  self._now_ns()))
        self.node.get_logger().info(f"episode {record.episode} done: {json.dumps(result)}")
