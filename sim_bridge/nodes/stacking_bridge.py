"""sim_bridge_node's block-stacking side (``env:=kuka-stacking``, ``kuka-stacking-conditional``):
the Kuka iiwa and four blocks in PyBullet (DIRECT, headless), driven plan by plan.

At each plan start (steps 0, 128, 256): publish the state (``observation``, labelled with its
stamp and step, and for kuka-stacking-conditional the episode's goal order, bottom block first;
``joint_states`` and ``block_poses`` with the same stamp), hold the simulated
clock until a plan stamped with that stamp arrives on ``plan_joint_trajectory`` (the first plan
waits up to ``plan_timeout``, later ones ``step_timeout``), then execute the whole plan: 128
control steps of per-step joint targets and attach values (``stacking_lockstep.plan_actions``),
publishing ``joint_states`` and ``block_poses`` after every step. No plan in time: the arm holds
still for the plan's 128 steps (WARN); an empty plan (the planner refused the state) ends the
episode there, as rgg eval does (WARN). A plan that fails the checks is refused
(ERROR) and the wait goes on; joint targets outside the limits are clipped (WARN). After three
plans the episode's record goes out on ``episode`` (JSON) and /diagnostics.
"""
from __future__ import annotations

import json
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from rclpy.duration import Duration
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import stacking_messages as sm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import cdr_header_stamp_ns, cdr_sequence_length, diagnostics_msg
from rgg_ros.interface.qos import qos_profile, reader_profile
from sim_bridge.bridge_config import BridgeConfig
from sim_bridge.episode_loop import EpisodeLoop
from sim_bridge.envs.kuka_stacking import N_BLOCKS, N_JOINTS, block_slice, state_names
from sim_bridge.nodes.locomotion_bridge import REPUBLISH_S, STRINGS_BEFORE_POINTS, THREAD_JOIN_TIMEOUT_S, Decision, \
    PlanMailbox
from sim_bridge.plan_follower import InvalidPlan
from sim_bridge.stacking_lockstep import (MAX_PLAN_POINTS, StackingEpisode, StackingRecord, control_dt, hold_actions,
                                          plan_actions)

# Every this many control steps wait (at most ACK_TIMEOUT_S) until reliable readers acknowledged
# the states: half the writers' depth, so none is overwritten unread (a plan runs 128 steps at once).
ACK_EVERY_STEPS = itf.ODOM_DEPTH // 2
ACK_TIMEOUT_S = 1.0


class StackingBridge:
    """The stacking simulator on ``node`` (the node's publishers, subscription, service, thread)."""

    def __init__(self, node, config: BridgeConfig):
        from sim_bridge.stacking_stepper import StackingStepper   # PyBullet: once the settings are known good

        self.node, self.config = node, config
        self.stepper = StackingStepper()
        self.env = self.stepper.env
        self.dt = control_dt(self.env.cfg)
        self.names = state_names()
        self._mailbox = PlanMailbox()
        self._observation_pub = node.create_publisher(Float32MultiArray, itf.OBSERVATION.name,
                                                      qos_profile(itf.OBSERVATION))
        self._joint_pub = node.create_publisher(JointState, itf.JOINT_STATES.name, qos_profile(itf.JOINT_STATES))
        self._blocks_pub = node.create_publisher(PoseArray, itf.BLOCK_POSES.name, qos_profile(itf.BLOCK_POSES))
        self._episode_pub = node.create_publisher(String, itf.EPISODE.name, qos_profile(itf.EPISODE))
        self._diagnostics = node.create_publisher(DiagnosticArray, itf.DIAGNOSTICS.name, qos_profile(itf.DIAGNOSTICS))
        node.create_subscription(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, self._on_plan,
                                 reader_profile(itf.PLAN_JOINT_TRAJECTORY), raw=True)
        self._stop = threading.Event()
        self._reset = threading.Event()
        self._episodes = EpisodeLoop(config.episodes, self._run_episode, self._report_episode, node.get_logger(),
                                     self._stop, self._reset)
        node.create_service(Trigger, itf.RESET_SERVICE, self._episodes.on_reset)
        self._record: StackingRecord | None = None
        self._steps_awaited = 0          # control steps the awaited plan is executed for
        self._goal = None                # conditional: the episode's goal order, labelled on the observation
        self._thread = threading.Thread(target=self._episodes.run, name="simulator", daemon=True)
        node.get_logger().info(
            f"{config.env} (Kuka iiwa, {N_BLOCKS} blocks, PyBullet), seed {config.seed}, "
            f"{config.episodes or 'unlimited'} episode(s) of {config.episode_steps} control steps "
            f"({self.dt * 1e3:.1f} ms each), a plan every 128 steps; joints {', '.join(sm.ARM_JOINTS)}")

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(THREAD_JOIN_TIMEOUT_S)
        self.stepper.close()

    # ------------------------------------------------------------------ callbacks (executor thread)
    def _on_plan(self, raw: bytes) -> None:
        stamp = cdr_header_stamp_ns(raw)
        points = cdr_sequence_length(raw, STRINGS_BEFORE_POINTS)
        awaited = self._mailbox.awaited()
        level, outcome = "ERROR", ""
        try:
            if points > MAX_PLAN_POINTS:   # refused before it costs any time or memory
                raise InvalidPlan(f"{points} points, more than {MAX_PLAN_POINTS}")
            if stamp != awaited:
                level, outcome = "WARN", (f"ignored: planned from state {stamp}, the simulator waits on "
                                          f"{awaited if awaited is not None else 'no state'}")
            else:
                decision = self._decide(sm.stacking_trajectory_arrays(deserialize_message(raw, JointTrajectory)))
                level, outcome = decision.level, decision.note
                if not self._mailbox.post(stamp, decision):
                    level, outcome = "WARN", "ignored: the simulator stopped waiting for it"
        except InvalidPlan as e:
            outcome = f"refused: {e}"
            if self._record is not None:
                self._record.refused_plans += 1
        self._report_plan(level, stamp, points, outcome)

    def _decide(self, plan: sm.StackingTrajectory) -> Decision:
        if not plan.positions:
            return Decision(None, "empty plan (the planner could not plan this state): the episode ends here", "WARN")
        actions, clipped = plan_actions(plan, self.dt, self._steps_awaited, self.env.lower, self.env.upper)
        if clipped:
            if self._record is not None:
                self._record.clipped_targets += clipped
            return Decision(actions, f"executing; {clipped} joint targets outside the joint limits clipped", "WARN")
        return Decision(actions, f"executing {len(actions)} control steps")

    def _report_plan(self, level: str, stamp: int, points: int, outcome: str) -> None:
        text = f"{itf.PLAN_JOINT_TRAJECTORY.name} with {points} points: {outcome}"
        if level == "ERROR":   # one logger call per severity: rclpy refuses a call site that changes it
            self.node.get_logger().error(text)
        elif level == "WARN":
            self.node.get_logger().warning(text)
        else:
            self.node.get_logger().info(text)
        values = {itf.FollowKeys.TOPIC: itf.PLAN_JOINT_TRAJECTORY.name, itf.FollowKeys.PLAN_STAMP: stamp,
                  itf.FollowKeys.POINTS: points, itf.FollowKeys.OUTCOME: outcome}
        self._diagnostics.publish(diagnostics_msg(itf.FOLLOW_STATUS_NAME, self.config.env, level, text, values,
                                                  self._now_ns()))

    # ------------------------------------------------------------------ simulator thread
    def _now_ns(self) -> int:
        return self.node.get_clock().now().nanoseconds

    def _publish_state(self, state: np.ndarray, step: int, with_observation: bool) -> tuple[int, Float32MultiArray]:
        """The state under one new stamp: joint_states, block_poses and (at a plan start) the observation."""
        stamp = self._now_ns()
        joints = self.env.p.getJointStates(self.env.robot, list(range(N_JOINTS)), physicsClientId=self.env.client)
        self._joint_pub.publish(lm.joint_state_msg(sm.ARM_JOINTS, [j[0] for j in joints], [j[1] for j in joints],
                                                   stamp, self.config.frame_id))
        positions = [state[block_slice(b, "pos")] for b in range(N_BLOCKS)]
        quaternions = [state[block_slice(b, "quat")] for b in range(N_BLOCKS)]
        self._blocks_pub.publish(sm.block_poses_msg(positions, quaternions, self.config.frame_id, stamp))
        msg = lm.observation_msg(state, self.names, stamp, step, goal=self._goal)
        if with_observation:
            self._observation_pub.publish(msg)
        return stamp, msg

    def _run_episode(self, index: int) -> StackingRecord | None:
        """One episode; None if it was abandoned (reset or shutdown)."""
        cfg = self.config
        if cfg.min_subscribers and not self._wait_for_subscribers():
            return None
        episode = StackingEpisode(self.stepper, cfg.env, index, cfg.seed + index, cfg.episode_steps)
        self._record = episode.record
        self._goal = episode.record.goal_order if episode.conditional else None
        self.node.get_logger().info(f"episode {index} (seed {cfg.seed + index}): goal order "
                                    f"{episode.record.goal_order} (bottom first)")
        plans = 0
        while not episode.done:
            steps = episode.steps_of_next_plan()
            self._steps_awaited = steps
            stamp, msg = self._publish_state(episode.state, episode.t, with_observation=True)
            timeout = cfg.plan_timeout if plans == 0 else cfg.step_timeout
            decision = self._wait_for_plan(stamp, msg, timeout)
            plans += 1
            if self._stop.is_set() or self._reset.is_set():
                self._mailbox.give_up()
                return None
            if decision is not None and decision.action is None:
                # the planner cannot plan this state: the episode ends here, as in rgg eval
                episode.record.planner_refused = True
                break
            if decision is None:
                episode.record.held_plans += 1
                self._report_step(episode.t, stamp, f"no plan within {timeout:g} s: holding still for {steps} steps")
                actions = hold_actions(episode.state, steps)
            else:
                episode.record.plans_applied += 1
                actions = decision.action
            for i, action in enumerate(actions[:steps]):
                if self._stop.is_set() or self._reset.is_set():
                    return None
                state = episode.execute(action)
                last = episode.done or i == steps - 1
                if not last:   # a plan's last state goes out once, as the next plan's start
                    self._publish_state(state, episode.t, with_observation=False)
                if (i + 1) % ACK_EVERY_STEPS == 0:
                    self._wait_acked()
        if not episode.record.planner_refused:   # (a refused state went out already)
            self._publish_state(episode.state, episode.t, with_observation=False)   # where the episode ended
        self._wait_acked()
        return episode.result()

    def _wait_acked(self) -> None:
        # As fast as possible, but never faster than reliable readers take the states: a keep-last
        # writer would otherwise drop what a busy reader (the recorder) has not acknowledged.
        for pub in (self._joint_pub, self._blocks_pub):
            pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))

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
        publishers = (self._observation_pub, self._joint_pub, self._blocks_pub, self._episode_pub, self._diagnostics)
        return self._episodes.wait_for_subscribers(publishers, self.config.min_subscribers,
                                                   "observation, joint_states, block_poses, episode and /diagnostics")

    def _report_step(self, step: int, stamp: int, what: str) -> None:
        text = f"step {step}: {what}"
        self.node.get_logger().warning(text)
        values = {"step": step, "state_stamp": stamp, "outcome": what}
        self._diagnostics.publish(diagnostics_msg(itf.STEP_STATUS_NAME, self.config.env, "WARN", text, values,
                                                  self._now_ns()))

    def _report_episode(self, record: StackingRecord) -> None:
        result = record.to_dict()
        self._episode_pub.publish(String(data=json.dumps(result)))
        level = "OK" if not (record.held_plans or record.refused_plans or record.planner_refused) else "WARN"
        what = (f"{record.correct_pairs} correct pairs of the goal order {record.goal_order}"
                if record.env.endswith("-conditional") else f"tower height {record.tower_height}")
        message = (f"episode {record.episode}: score {record.normalized_score:.1f} ({what}), {record.steps} steps, "
                   f"{record.plans_applied} plans executed, {record.held_plans} held"
                   + (", ended at a state the planner refused" if record.planner_refused else ""))
        self._diagnostics.publish(diagnostics_msg(itf.EPISODE_STATUS_NAME, record.env, level, message, result,
                                                  self._now_ns()))
        self.node.get_logger().info(f"episode {record.episode} done: {json.dumps(result)}")
