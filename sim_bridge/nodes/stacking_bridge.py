"""sim_bridge_node's block-stacking side (``env:=kuka-stacking``, ``kuka-stacking-conditional``):
the Kuka iiwa and four blocks in PyBullet (DIRECT, headless), driven plan by plan.

At each episode start: the goal order on ``stacking_goal`` (bottom block first; empty for
kuka-stacking), stamped with the episode's first state. At each plan start (steps 0, 128, 256):
publish the state (``observation``, labelled with its stamp and step, and for
kuka-stacking-conditional the goal order; ``joint_states``, the arm's joints and the gripper's
hold on each block, and ``block_poses`` with the same stamp), hold the simulated clock until a
plan stamped with that stamp arrives, its arm part on ``plan_joint_trajectory`` and its gripper
part on ``plan_attach`` (the first plan waits up to ``plan_timeout``, later ones
``step_timeout``), then execute the whole plan: 128 control steps of per-step joint targets and
attach values (``stacking_lockstep.plan_actions``), publishing ``joint_states`` and
``block_poses`` after every step. No plan in time: the arm holds
still for the plan's 128 steps (WARN); an empty plan (the planner refused the state) ends the
episode there, as rgg eval does (WARN). A plan that fails the checks is refused
(ERROR) and the wait goes on; joint targets outside the limits are clipped (WARN). After three
plans the episode's record goes out on ``episode`` (JSON) and /diagnostics.
"""
from __future__ import annotations

import threading

import numpy as np
from geometry_msgs.msg import PoseArray
from rclpy.duration import Duration
from std_msgs.msg import Float32MultiArray, Int32MultiArray
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import stacking_messages as sm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile, reader_profile
from rgg_ros.interface.stacking_inputs import goal_order_msg
from sim_bridge.bridge_config import BridgeConfig
from rgg_ros.tasks.stacking_spec import N_BLOCKS, N_JOINTS, attached_flags, block_slice, state_names
from sim_bridge.nodes.lockstep_bridge import Decision, LockstepBridge
from sim_bridge.stacking_lockstep import (MAX_PLAN_POINTS, StackingEpisode, StackingRecord, checked_part, control_dt,
                                          hold_actions, plan_actions)

# Every this many control steps wait (at most ACK_TIMEOUT_S) until reliable readers acknowledged
# the states: half the writers' depth, so none is overwritten unread (a plan runs 128 steps at once).
ACK_EVERY_STEPS = itf.ODOM_DEPTH // 2
ACK_TIMEOUT_S = 1.0


class StackingBridge(LockstepBridge):
    """The stacking simulator on ``node`` (the node's publishers, subscription, service, thread)."""

    REPORTS_APPLIED_PLANS = True    # three plans an episode: each one's fate is worth a status
    PLAN_TOPICS = f"{itf.PLAN_JOINT_TRAJECTORY.name} + {itf.PLAN_ATTACH.name}"

    def __init__(self, node, config: BridgeConfig):
        from sim_bridge.stacking_stepper import StackingStepper   # PyBullet: once the settings are known good

        self.stepper = StackingStepper()
        self.env = self.stepper.env
        self.dt = control_dt(self.env.cfg)
        self.names = state_names()
        self.max_points = MAX_PLAN_POINTS
        self._steps_awaited = 0          # control steps the awaited plan is executed for
        self._goal = None                # conditional: the episode's goal order, labelled on the observation
        self._blocks_pub = node.create_publisher(PoseArray, itf.BLOCK_POSES.name, qos_profile(itf.BLOCK_POSES))
        self._goal_pub = node.create_publisher(Int32MultiArray, itf.STACKING_GOAL.name, qos_profile(itf.STACKING_GOAL))
        # The awaited plan's parts as they come (either first): (stamp, arrays) of each
        self._parts_lock = threading.Lock()
        self._arm_part: tuple[int, sm.StackingTrajectory] | None = None
        self._attach_part: tuple[int, sm.StackingTrajectory] | None = None
        self._state_msgs: tuple = ()     # the awaited state's joint_states and block_poses, to republish
        super().__init__(node, config, self.dt, state_publishers=((self._blocks_pub, itf.BLOCK_POSES.name),))
        node.create_subscription(JointTrajectory, itf.PLAN_ATTACH.name, self._on_attach,
                                 reader_profile(itf.PLAN_ATTACH), raw=True)
        node.get_logger().info(
            f"{config.env} (Kuka iiwa, {N_BLOCKS} blocks, PyBullet), seed {config.seed}, "
            f"{config.episodes or 'unlimited'} episode(s) of {config.episode_steps} control steps "
            f"({self.dt * 1e3:.1f} ms each), a plan every 128 steps; joints {', '.join(sm.ARM_JOINTS)}")

    def _close_simulator(self) -> None:
        self.stepper.close()

    # ------------------------------------------------------------------ callbacks (executor thread)
    def _decide(self, plan: sm.StackingTrajectory) -> Decision | None:
        """The arm's part of the awaited plan: decided once its attach part (same stamp) is here too."""
        if not plan.positions:
            return Decision(None, "empty plan (the planner could not plan this state): the episode ends here", "WARN")
        checked_part(plan, sm.ARM_JOINTS, "arm trajectory", self.dt)     # refused at once, alone
        with self._parts_lock:
            self._arm_part = (plan.stamp_ns, plan)
            attach = self._attach_part
        if attach is None or attach[0] != plan.stamp_ns:
            return None      # _on_attach decides when it comes
        return self._decide_parts(plan, attach[1])

    def _on_attach(self, raw: bytes) -> None:
        self._take_plan_part(raw, itf.PLAN_ATTACH.name, self._decide_attach)

    def _decide_attach(self, attach: sm.StackingTrajectory) -> Decision | None:
        if not attach.positions:
            return None      # a refused state: its empty arm trajectory says so
        checked_part(attach, sm.ATTACH_JOINTS, "attach trajectory", self.dt)
        with self._parts_lock:
            self._attach_part = (attach.stamp_ns, attach)
            arm = self._arm_part
        if arm is None or arm[0] != attach.stamp_ns:
            return None      # _decide decides when the arm's part comes
        return self._decide_parts(arm[1], attach)

    def _decide_parts(self, arm: sm.StackingTrajectory, attach: sm.StackingTrajectory) -> Decision:
        actions, clipped = plan_actions(arm, attach, self.dt, self._steps_awaited, self.env.lower, self.env.upper)
        if clipped:
            if self._record is not None:
                self._record.clipped_targets += clipped
            return Decision(actions, f"executing; {clipped} joint targets outside the joint limits clipped", "WARN")
        return Decision(actions, f"executing {len(actions)} control steps")

    # ------------------------------------------------------------------ simulator thread
    def _publish_state(self, state: np.ndarray, step: int, with_observation: bool) -> tuple[int, Float32MultiArray]:
        """The state under one new stamp: joint_states (the arm's joints, then the gripper's hold on
        each block as ``block<i>_attach``, 1 held, 0 free), block_poses and (at a plan start) the observation."""
        stamp = self._now_ns()
        joints = self.env.p.getJointStates(self.env.robot, list(range(N_JOINTS)), physicsClientId=self.env.client)
        held = attached_flags(state).tolist()
        joint_msg = lm.joint_state_msg(sm.ARM_JOINTS + sm.ATTACH_JOINTS, [j[0] for j in joints] + held,
                                       [j[1] for j in joints] + [0.0] * N_BLOCKS, stamp, self.config.frame_id)
        self._joint_pub.publish(joint_msg)
        positions = [state[block_slice(b, "pos")] for b in range(N_BLOCKS)]
        quaternions = [state[block_slice(b, "quat")] for b in range(N_BLOCKS)]
        blocks_msg = sm.block_poses_msg(positions, quaternions, self.config.frame_id, stamp)
        self._blocks_pub.publish(blocks_msg)
        msg = lm.observation_msg(state, self.names, stamp, step, goal=self._goal)
        if with_observation:
            self._state_msgs = (joint_msg, blocks_msg)
            self._observation_pub.publish(msg)
        return stamp, msg

    def _republish_state(self, msg: Float32MultiArray) -> None:
        """The awaited state again on every topic it is read from (observation, or joint_states and
        block_poses: a planner reads them best-effort and plans each stamp once)."""
        super()._republish_state(msg)
        for pub, state_msg in zip((self._joint_pub, self._blocks_pub), self._state_msgs):
            pub.publish(state_msg)

    def _publish_goal(self, order, stamp_ns: int) -> None:
        """The task's goal order before its first state, acknowledged by reliable readers first, so
        a planner reading stacking_goal has it when that state comes."""
        self._goal_pub.publish(goal_order_msg(order, stamp_ns))
        self._goal_pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))

    def _run_episode(self, index: int) -> StackingRecord | None:
        """One episode; None if it was abandoned (reset or shutdown)."""
        cfg = self.config
        if cfg.min_subscribers and not self._wait_for_subscribers():
            return None
        episode = StackingEpisode(self.stepper, cfg.env, index, cfg.seed + index, cfg.episode_steps)
        self.clock.advance()   # a reset takes a step too: every state has its own stamp
        self._record = episode.record
        self._goal = episode.record.goal_order if episode.conditional else None
        self._publish_goal(self._goal or [], self._now_ns())     # the stamp the first state gets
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
                self.clock.advance()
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

    def _episode_summary(self, record: StackingRecord) -> tuple[str, str]:
        level = "OK" if not (record.held_plans or record.refused_plans or record.planner_refused) else "WARN"
        what = (f"{record.correct_pairs} correct pairs of the goal order {record.goal_order}"
                if record.env.endswith("-conditional") else f"tower height {record.tower_height}")
        message = (f"episode {record.episode}: score {record.normalized_score:.1f} ({what}), {record.steps} steps, "
                   f"{record.plans_applied} plans executed, {record.held_plans} held"
                   + (", ended at a state the planner refused" if record.planner_refused else ""))
        return level, message
