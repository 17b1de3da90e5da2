"""sim_bridge_node's locomotion side (``env:=hopper-medium``, walker2d-*, halfcheetah-*): a
MuJoCo body stepped in lockstep with the planner.

At every control step: publish the state (``observation``, labelled and stamped, and
``joint_states``, both with that state's stamp), hold the simulated clock until a plan stamped
with that stamp arrives on ``plan_joint_trajectory`` (at most ``plan_timeout`` for an episode's
first step, ``step_timeout`` after), apply its first action, step. No plan in time, or an empty
plan (the planner could not plan that state): a zero action, WARN on /diagnostics. A plan that
fails the checks is refused (ERROR) and the step keeps waiting; an action outside the action space
is clipped and reported (WARN). A fall or ``max_steps`` ends the episode: its record goes out on
``episode`` (JSON) and /diagnostics.
"""
from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import cdr_header_stamp_ns, cdr_sequence_length, diagnostics_msg
from rgg_ros.interface.qos import qos_profile, reader_profile
from sim_bridge.bridge_config import BridgeConfig
from sim_bridge.episode_loop import EpisodeLoop
from sim_bridge.envs.locomotion import EPISODE_STEPS
from sim_bridge.locomotion_stepper import (EpisodeRecord, LockstepEpisode, check_joint_values, first_action,
                                           layout_joint_names, observation_names)
from sim_bridge.plan_follower import MAX_PLAN_EPISODES, InvalidPlan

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
    level: str = "OK"      # how the plan is reported: OK (applied as planned) is not reported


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


class LocomotionBridge:
    """The locomotion simulator on ``node`` (the node's publishers, subscription, service, thread)."""

    def __init__(self, node, config: BridgeConfig):
        from sim_bridge.envs.locomotion import LocomotionEnv  # MuJoCo: once the settings are known good

        self.node, self.config = node, config
        self.env = LocomotionEnv(config.robot)
        self.joints = layout_joint_names(self.env.joint_names())
        self.observation_names = observation_names(self.joints)
        self.action_dim = self.env.spec.action_dim
        # A plan may be longer than a shortened episode (max_steps), never longer than two time limits.
        self.max_points = MAX_PLAN_EPISODES * EPISODE_STEPS + 1
        self._mailbox = PlanMailbox()
        self._observation_pub = node.create_publisher(Float32MultiArray, itf.OBSERVATION.name,
                                                      qos_profile(itf.OBSERVATION))
        self._joint_pub = node.create_publisher(JointState, itf.JOINT_STATES.name, qos_profile(itf.JOINT_STATES))
        self._episode_pub = node.create_publisher(String, itf.EPISODE.name, qos_profile(itf.EPISODE))
        self._diagnostics = node.create_publisher(DiagnosticArray, itf.DIAGNOSTICS.name, qos_profile(itf.DIAGNOSTICS))
        # Taken serialized: the point count is bounded before the message is turned into Python.
        node.create_subscription(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, self._on_plan,
                                 reader_profile(itf.PLAN_JOINT_TRAJECTORY), raw=True)
        self._stop = threading.Event()
        self._reset = threading.Event()
        self._episodes = EpisodeLoop(config.episodes, self._run_episode, self._report_episode, node.get_logger(),
                                     self._stop, self._reset)
        node.create_service(Trigger, itf.RESET_SERVICE, self._episodes.on_reset)
        self._record: EpisodeRecord | None = None
        self._thread = threading.Thread(target=self._episodes.run, name="simulator", daemon=True)
        node.get_logger().info(
            f"{config.env} ({self.env.spec.gym_id}), seed {config.seed}, {config.episodes or 'unlimited'} episode(s) "
            f"of at most {config.episode_steps} steps in lockstep with the planner; joints {', '.join(self.joints)}")

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(THREAD_JOIN_TIMEOUT_S)
        self.env.close()

    # ------------------------------------------------------------------ callbacks (executor thread)
    def _on_plan(self, raw: bytes) -> None:
        stamp = cdr_header_stamp_ns(raw)
        points = cdr_sequence_length(raw, STRINGS_BEFORE_POINTS)
        awaited = self._mailbox.awaited()
        level, outcome = "ERROR", ""
        try:
            if points > self.max_points:   # refused before it costs any time or memory
                raise InvalidPlan(f"{points} points, more than {self.max_points}")
            if stamp != awaited:
                level, outcome = "WARN", (f"ignored: planned from state {stamp}, the simulator waits on "
                                          f"{awaited if awaited is not None else 'no state'}")
            else:
                decision = self._decide(lm.joint_trajectory_arrays(deserialize_message(raw, JointTrajectory)))
                level, outcome = decision.level, decision.note
                if not self._mailbox.post(stamp, decision):
                    level, outcome = "WARN", "ignored: the step stopped waiting for it"
        except InvalidPlan as e:
            outcome = f"refused: {e}"
            if self._record is not None:
                self._record.refused_plans += 1
        if level != "OK":   # a plan per control step: only what went wrong is reported
            self._report_plan(level, stamp, points, outcome)

    def _decide(self, plan: lm.TrajectoryArrays) -> Decision:
        if not plan.efforts:
            return Decision(None, "empty plan (the planner could not plan this state): zero action", "WARN")
        action, clipped = first_action(plan.efforts, self.action_dim, self.env.action_low, self.env.action_high)
        check_joint_values(plan.positions, plan.velocities)
        if clipped:
            if self._record is not None:
                self._record.clipped_actions += 1
            return Decision(action, f"applied, clipped to the action space: {np.round(action, 4).tolist()}", "WARN")
        return Decision(action, "applied")

    def _report_plan(self, level: str, stamp: int, points: int, outcome: str) -> None:
        text = f"{itf.PLAN_JOINT_TRAJECTORY.name} with {points} points: {outcome}"
        if level == "ERROR":   # one logger call per severity: rclpy refuses a call site that changes it
            self.node.get_logger().error(text)
        else:
            self.node.get_logger().warning(text)
        values = {itf.FollowKeys.TOPIC: itf.PLAN_JOINT_TRAJECTORY.name, itf.FollowKeys.PLAN_STAMP: stamp,
                  itf.FollowKeys.POINTS: points, itf.FollowKeys.OUTCOME: outcome}
        self._diagnostics.publish(diagnostics_msg(itf.FOLLOW_STATUS_NAME, self.config.env, level, text, values,
                                                  self._now_ns()))

    # ------------------------------------------------------------------ simulator thread
    def _now_ns(self) -> int:
        return self.node.get_clock().now().nanoseconds

    def _publish_state(self, observation: np.ndarray, step: int,
                       with_observation: bool = True) -> tuple[int, Float32MultiArray]:
        """The state under one new stamp: joint_states, and (unless the episode ended) the observation."""
        stamp = self._now_ns()
        qpos, qvel = self.env.joint_state()
        self._joint_pub.publish(lm.joint_state_msg(self.joints, qpos, qvel, stamp))
        msg = lm.observation_msg(observation, self.observation_names, stamp, step)
        if with_observation:
            self._observation_pub.publish(msg)
        return stamp, msg

    def _run_episode(self, index: int) -> EpisodeRecord | None:
        """One episode; None if it was abandoned (reset or shutdown)."""
        cfg = self.config
        if cfg.min_subscribers and not self._wait_for_subscribers():
            return None
        episode = LockstepEpisode(self.env, cfg.env, index, cfg.seed + index, cfg.episode_steps)
        self._record = episode.record
        self.node.get_logger().info(f"episode {index} (seed {cfg.seed + index}): start "
                                    f"{np.round(episode.observation, 3).tolist()}")
        while not episode.done:
            stamp, msg = self._publish_state(episode.observation, episode.t)
            timeout = cfg.plan_timeout if episode.t == 0 else cfg.step_timeout
            decision = self._wait_for_plan(stamp, msg, timeout)
            if self._stop.is_set() or self._reset.is_set():
                self._mailbox.give_up()
                return None
            if decision is None or decision.action is None:
                episode.record.zero_actions += 1
                if decision is None:
                    self._report_step(episode.t, stamp, f"no plan within {timeout:g} s: zero action")
                episode.apply(episode.zero_action())
            else:
                episode.record.plans_applied += 1
                episode.apply(decision.action)
        self._publish_state(episode.observation, episode.t, with_observation=False)   # where the episode ended
        return episode.result()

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
            self._observation_pub.publish(msg)
        return None

    def _wait_for_subscribers(self) -> bool:
        publishers = (self._observation_pub, self._joint_pub, self._episode_pub, self._diagnostics)
        return self._episodes.wait_for_subscribers(publishers, self.config.min_subscribers,
                                                   "observation, joint_states, episode and /diagnostics")

    def _report_step(self, step: int, stamp: int, what: str) -> None:
        text = f"step {step}: {what}"
        self.node.get_logger().warning(text)
        values = {"step": step, "state_stamp": stamp, "outcome": what}
        self._diagnostics.publish(diagnostics_msg(itf.STEP_STATUS_NAME, self.config.env, "WARN", text, values,
                                                  self._now_ns()))

    def _report_episode(self, record: EpisodeRecord) -> None:
        result = record.to_dict()
        self._episode_pub.publish(String(data=json.dumps(result)))
        level = "WARN" if record.fell else "OK"
        message = (f"episode {record.episode}: score {record.normalized_score:.1f} (return "
                   f"{record.episode_return:.1f}), {record.steps} steps, {'fell' if record.fell else 'did not fall'}")
        self._diagnostics.publish(diagnostics_msg(itf.EPISODE_STATUS_NAME, record.env, level, message, result,
                                                  self._now_ns()))
        self.node.get_logger().info(f"episode {record.episode} done: {json.dumps(result)}")
