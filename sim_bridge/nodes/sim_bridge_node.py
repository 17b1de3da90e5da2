"""sim_bridge_node: a headless Maze2D simulator on ROS 2 that follows the latest plan (a
locomotion or inverted-pendulum ``env`` runs in lockstep with the planner instead:
``sim_bridge.nodes.locomotion_bridge``;
block stacking, ``kuka-stacking``, plan by plan: ``sim_bridge.nodes.stacking_bridge``).

Publishes ``odom`` every simulator step (and the same pose on ``/tf``: ``map -> odom`` latched on
``/tf_static``, ``odom -> base_link`` per state, ``sim_bridge.nodes.tf_publisher``; ``odom_frame``
publishes odometry in ``odom`` instead of ``map``) and ``goal_pose`` at each episode start; follows the
newest plan with Diffuser's waypoint controller (``plan_trajectory`` by default: the plan with
the planned velocities the controller uses; the ``plan`` Path with ``follow:=plan``); publishes
each finished episode's return, normalized score and success on ``episode`` (JSON in
std_msgs/String) and ``/diagnostics``; service ``reset`` (std_srvs/Trigger) abandons the current
episode and starts the next.

The simulator runs on its own thread (paced by ``rate``, or as fast as possible); the executor
thread only hands plans to the follower. Every stamp is simulated time, published on ``/clock``
(``sim_bridge.sim_clock``): run the other nodes with ``use_sim_time`` to share it. With ``wait_for_plan`` the simulated clock stands still
at each episode start until the planner answers, as in the paper's protocol (plan at t = 0).
"""
from __future__ import annotations

import json
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import MultiDOFJointTrajectory

from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import (MalformedMessage, cdr_header_stamp_ns, cdr_sequence_length, deserialize_plan,
                                       diagnostics_msg, goal_msg, odometry_msg)
from rgg_ros.interface.qos import qos_profile, reader_profile
from rgg_ros.interface.spinning import spin_containing_errors
from sim_bridge.bridge_config import DESCRIPTIONS, BridgeConfig, config_fields
from sim_bridge.episode_loop import IDLE_POLL_S, EpisodeLoop
from sim_bridge.nodes import conversions as cv
from sim_bridge.nodes.clock_publisher import ClockPublisher
from sim_bridge.nodes import tf_publisher
from rgg_ros.interface.transforms import Transform
from sim_bridge.plan_follower import (IGNORED, MAX_PLAN_EPISODES, EpisodeResult, EpisodeScore, InvalidPlan, PlanFollower, PlanLimits,
                                      episode_start_goal)

THREAD_JOIN_TIMEOUT_S = 5.0
# How long a node done with its episodes waits for reliable readers to acknowledge what it sent
FLUSH_TIMEOUT_S = 2.0
# Flow control at rate 0: every this many steps wait (at most ACK_TIMEOUT_S) until reliable
# readers acknowledged the odometry; half the writer's depth, so none is overwritten unread.
ACK_EVERY_STEPS = itf.ODOM_DEPTH // 2
ACK_TIMEOUT_S = 1.0


class SimBridgeNode(Node):
    def __init__(self, **kwargs):
        super().__init__(itf.SIM_BRIDGE_NODE_NAME, **kwargs)
        for name, default in config_fields():
            self.declare_parameter(name, default, ParameterDescriptor(description=DESCRIPTIONS[name], read_only=True))
        # Invalid settings end the node here, with the reason (ValueError from BridgeConfig).
        self.config = BridgeConfig(**{name: self.get_parameter(name).value for name, _ in config_fields()})
        self.done = threading.Event()   # set once the episodes are done (main then ends the process)
        self.locomotion = None   # the lockstep side (locomotion or stacking), where env names one
        if self.config.body is not None:
            from sim_bridge.nodes.locomotion_bridge import LocomotionBridge

            self.locomotion = LocomotionBridge(self, self.config)
            return
        if self.config.stacking:
            from sim_bridge.nodes.stacking_bridge import StackingBridge

            self.locomotion = StackingBridge(self, self.config)
            return

        from sim_bridge.envs.maze2d import Maze2DEnv  # MuJoCo: imported once the settings are known good
        self.env = Maze2DEnv(self.config.env, multi_task=self.config.multi_task)
        self.follower = PlanFollower(self.env.dt)
        self._limits = PlanLimits.for_episode(self.config.frame_id, self.env.episode_steps, self.env.dt)
        self._clock = ClockPublisher(self, self.env.dt)   # every stamp is simulated time

        self._odom_pub = self.create_publisher(Odometry, itf.ODOM.name, qos_profile(itf.ODOM))
        cfg = self.config
        self._map_to_odom = Transform.planar(cfg.odom_x, cfg.odom_y, cfg.odom_yaw)
        self._frames = None
        if (reason := tf_publisher.unavailable_reason()) is None:
            self._frames = tf_publisher.TfPublisher(self, cfg.frame_id, cfg.tf_odom_frame, cfg.child_frame_id,
                                                    self._map_to_odom)
            self._frames.publish_static(self._clock.now_ns)
        else:
            self.get_logger().warning(reason)
        self._goal_pub = self.create_publisher(PoseStamped, itf.GOAL_POSE.name, qos_profile(itf.GOAL_POSE))
        self._episode_pub = self.create_publisher(String, itf.EPISODE.name, qos_profile(itf.EPISODE))
        self._diagnostics = self.create_publisher(DiagnosticArray, itf.DIAGNOSTICS.name, qos_profile(itf.DIAGNOSTICS))
        # Plans are taken serialized: their length is checked before they are turned into Python.
        if self.config.follow == itf.PLAN_TRAJECTORY.name:
            self.create_subscription(MultiDOFJointTrajectory, itf.PLAN_TRAJECTORY.name, self._on_trajectory,
                                     reader_profile(itf.PLAN_TRAJECTORY), raw=True)
        else:
            self.create_subscription(Path, itf.PLAN.name, self._on_plan, reader_profile(itf.PLAN), raw=True)

        self._stop = threading.Event()
        self._reset = threading.Event()
        self._episodes = EpisodeLoop(self.config.episodes, self._run_episode, self._report, self.get_logger(),
                                     self._stop, self._reset, alive=lambda: rclpy.ok(context=self.context),
                                     on_done=self.episodes_done_callback())
        self.create_service(Trigger, itf.RESET_SERVICE, self._episodes.on_reset)
        self._thread = threading.Thread(target=self._episodes.run, name="simulator", daemon=True)
        self.get_logger().info(
            f"{self.config.env}{' multi-task' if self.config.multi_task else ''}, seed {self.config.seed}, "
            f"{self.config.episodes or 'unlimited'} episode(s) of {self.env.episode_steps} steps, "
            f"rate {self.config.rate or 'as fast as possible'}{' Hz' if self.config.rate else ''}")

    def episodes_done_callback(self):
        """What the episode loop calls after the last episode: None (idle until reset) where
        ``wait_after_episodes`` says to stay, else a flush of what was published and ``done``."""
        if self.config.wait_after_episodes:
            return None

        def finish() -> None:
            # the last episode's record must reach its readers before the process ends
            for publisher in self.publishers:
                publisher.wait_for_all_acked(Duration(seconds=FLUSH_TIMEOUT_S))
            self.done.set()
        return finish

    def start(self) -> None:
        if self.locomotion is not None:
            return self.locomotion.start()
        self._thread.start()

    def stop(self) -> None:
        if self.locomotion is not None:
            return self.locomotion.stop()
        self._stop.set()
        self._thread.join(THREAD_JOIN_TIMEOUT_S)
        self.env.close()

    # ------------------------------------------------------------------ callbacks (executor thread)
    def _on_plan(self, raw: bytes) -> None:
        self._follow(itf.PLAN.name, raw, Path, cv.timed_plan, strings_before=0)

    def _on_trajectory(self, raw: bytes) -> None:
        # The points come after the joint_names (a sequence of strings).
        self._follow(itf.PLAN_TRAJECTORY.name, raw, MultiDOFJointTrajectory, cv.timed_trajectory, strings_before=1)

    def _follow(self, topic: str, raw: bytes, msg_type, to_plan, strings_before: int) -> None:
        """Check a received plan, hand it to the follower, and say what became of it on /diagnostics.
        A plan that fails the checks is refused (ERROR) and the episode goes on as before."""
        stamp = points = -1          # unknown until the message reads
        level = "ERROR"
        try:
            stamp, points = cdr_header_stamp_ns(raw), cdr_sequence_length(raw, strings_before)
            if points > self._limits.max_points:   # refused before it costs any time or memory
                raise InvalidPlan(f"{points} points, more than {self._limits.max_points} "
                                  f"({MAX_PLAN_EPISODES} episodes of steps)")
            outcome = self.follower.offer(to_plan(deserialize_plan(raw, msg_type), self._limits))
            level = "WARN" if outcome.startswith(IGNORED) else "OK"
        except (InvalidPlan, MalformedMessage) as e:
            outcome = f"refused: {e}"
        text = f"{topic} with {points} points: {outcome}"
        if level == "ERROR":   # one logger call per severity: rclpy refuses a call site that changes it
            self.get_logger().error(text)
        else:
            self.get_logger().info(text)
        values = {itf.FollowKeys.TOPIC: topic, itf.FollowKeys.PLAN_STAMP: stamp, itf.FollowKeys.POINTS: points,
                  itf.FollowKeys.OUTCOME: outcome}
        self._diagnostics.publish(diagnostics_msg(itf.FOLLOW_STATUS_NAME, self.config.env, level, text, values,
                                                     self._now_ns()))

    # ------------------------------------------------------------------ simulator thread
    def _now_ns(self) -> int:
        return self._clock.now_ns

    def _publish_state(self, state, step: int) -> int:
        stamp = self._now_ns()
        self.follower.record_state(stamp, step, state)
        if self._frames is not None:   # before the odometry: a planner reading TF has the pose with it
            self._frames.publish_state(state, stamp)
        self._odom_pub.publish(self._odometry(state, stamp))
        return stamp

    def _odometry(self, state, stamp_ns: int) -> Odometry:
        """The state as Odometry: in frame_id, or in odom_frame (the pose moved into odom; the
        twist, in the body's axes which are the map's, unchanged)."""
        cfg = self.config
        if not cfg.odom_frame:
            return odometry_msg(state, stamp_ns, cfg.frame_id, cfg.child_frame_id)
        base = tf_publisher.base_in_odom(state[:2], self._map_to_odom)
        return odometry_msg([*base.translation[:2], *state[2:4]], stamp_ns, cfg.odom_frame, cfg.child_frame_id,
                            yaw=base.yaw)

    def _run_episode(self, index: int) -> EpisodeResult | None:
        """One episode to the time limit; None if it was abandoned (reset or shutdown)."""
        cfg, env = self.config, self.env
        if cfg.min_subscribers and not self._wait_for_subscribers():
            return None
        start, goal = episode_start_goal(env.sample_start_goal, cfg.seed, index)
        obs = env.reset(start=start, goal=goal)
        self._clock.advance()   # a reset takes a step too: every state has its own stamp
        self.follower.new_episode(obs)
        stamp = self._publish_state(obs, 0)
        # The goal carries the stamp of the episode's first state: the planner plans from that state.
        self._goal_pub.publish(goal_msg(goal, stamp, cfg.frame_id))
        self.get_logger().info(f"episode {index}: start {obs[:2].round(3).tolist()}, goal {goal.round(3).tolist()}")
        score = EpisodeScore(EpisodeResult(index, cfg.seed + index, cfg.env, obs.round(6).tolist(),
                                           goal.round(6).tolist(), start_stamp_ns=stamp), env.normalized_score)
        if cfg.wait_for_plan and not self._wait_for_plan(obs, stamp):
            return None
        period = 1.0 / cfg.rate if cfg.rate else 0.0
        next_tick = time.monotonic()
        for t in range(env.episode_steps):
            if self._stop.is_set() or self._reset.is_set():
                return None
            r = env.step(self.follower.action(obs, t))
            self._clock.advance()
            score.add(r.reward, r.wall_contact)
            obs = r.observation
            self._publish_state(obs, t + 1)
            if period:
                next_tick += period
                self._stop.wait(max(0.0, next_tick - time.monotonic()))
            elif (t + 1) % ACK_EVERY_STEPS == 0:
                # As fast as possible, but never faster than reliable readers take odometry: a
                # keep-last writer would otherwise drop what a busy reader has not acknowledged.
                self._odom_pub.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        return score.finish(self.follower.plans_adopted)

    def _wait_for_subscribers(self) -> bool:
        """Until every topic of ours has ``min_subscribers`` matched readers (False if stopped)."""
        publishers = (self._odom_pub, self._goal_pub, self._episode_pub, self._diagnostics)
        return self._episodes.wait_for_subscribers(publishers, self.config.min_subscribers, "each topic")

    def _wait_for_plan(self, state, stamp_ns: int) -> bool:
        """Wait (simulated clock stopped) for the planner's answer; False if abandoned meanwhile.
        The standing state is published again every poll, as a robot's odometry keeps coming:
        a planner reading odometry best-effort may have lost the first one."""
        deadline = time.monotonic() + self.config.plan_timeout
        odom = self._odometry(state, stamp_ns)
        while not self.follower.wait_decision(IDLE_POLL_S):
            self._odom_pub.publish(odom)
            if self._stop.is_set() or self._reset.is_set():
                return False
            if time.monotonic() > deadline:
                self.get_logger().warning(f"no plan within {self.config.plan_timeout} s: the episode runs "
                                          f"holding its start position")
                return True
        return True

    def _report(self, result: EpisodeResult) -> None:
        self._episode_pub.publish(cv.episode_msg(result))
        self._diagnostics.publish(cv.episode_diagnostics(result, self._now_ns()))
        self.get_logger().info(f"episode {result.episode} done: {json.dumps(result.to_dict())}")


def main(args=None) -> int:
    rclpy.init(args=args)
    node = None
    executor = SingleThreadedExecutor()
    try:
        node = SimBridgeNode()
        executor.add_node(node)
        # done with its episodes (unless wait_after_episodes): the spin below returns, exit code 0
        threading.Thread(target=lambda: node.done.wait() and executor.shutdown(), name="exit when done",
                         daemon=True).start()
        node.start()
        spin_containing_errors(executor, node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as e:  # invalid parameters: one clear line, no traceback
        rclpy.logging.get_logger(itf.SIM_BRIDGE_NODE_NAME).error(str(e))
        return 2
    finally:
        try:
            if node is not None:
                node.stop()
                node.destroy_node()
            executor.shutdown()
        except KeyboardInterrupt:   # a second Ctrl-C while stopping: end now, without a traceback
            pass
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
