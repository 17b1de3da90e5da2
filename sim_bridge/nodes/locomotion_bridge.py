"""sim_bridge_node's locomotion side (``env:=hopper-medium``, walker2d-*, halfcheetah-*, and the
inverted pendulum, ``invertedpendulum-*``): a MuJoCo body stepped in lockstep with the planner.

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

import numpy as np
from std_msgs.msg import Float32MultiArray

from rgg_ros.interface import locomotion_messages as lm
from sim_bridge.bridge_config import BridgeConfig
from rgg_ros.tasks.locomotion_spec import EPISODE_STEPS
from sim_bridge.locomotion_stepper import (EpisodeRecord, LockstepEpisode, check_joint_values, first_action,
                                           layout_joint_names, observation_names)
from sim_bridge.nodes.lockstep_bridge import Decision, LockstepBridge
from sim_bridge.plan_follower import MAX_PLAN_EPISODES, InvalidPlan


def check_plan_layout(plan: lm.TrajectoryArrays, joints: tuple[str, ...], max_span_ns: int) -> None:
    """InvalidPlan if the plan is not one for this body: other joint names, a point without one
    position (and velocity) per actuated joint, times that do not start at >= 0 and increase or
    span more than ``max_span_ns``."""
    if tuple(plan.joint_names) != tuple(joints):
        raise InvalidPlan(f"joint_names {', '.join(map(str, plan.joint_names))[:200]!r}; expected {', '.join(joints)}")
    for i, (q, v) in enumerate(zip(plan.positions, plan.velocities)):
        if len(q) != len(joints) or len(v) not in (0, len(joints)):
            raise InvalidPlan(f"point {i} carries {len(q)} positions and {len(v)} velocities; the body has "
                              f"{len(joints)} actuated joints ({', '.join(joints)})")
    times = np.asarray(plan.times_ns, dtype=np.int64)
    if len(times) and (times[0] < 0 or np.any(np.diff(times) <= 0)):
        raise InvalidPlan("time_from_start must start at >= 0 and strictly increase")
    if len(times) and times[-1] > max_span_ns:
        raise InvalidPlan(f"the plan spans {times[-1] / 1e9:.1f} s, more than {MAX_PLAN_EPISODES} episodes")


class LocomotionBridge(LockstepBridge):
    """The locomotion simulator on ``node`` (the node's publishers, subscription, service, thread)."""

    REPORTS_APPLIED_PLANS = False   # a plan per control step: only what went wrong is reported
    LATE_PLAN_NOTE = "ignored: the step stopped waiting for it"

    def __init__(self, node, config: BridgeConfig):
        from sim_bridge.envs.locomotion import LocomotionEnv # MuJoCo: once the settings are known good

        self.env = LocomotionEnv(config.body)
        self.joints = layout_joint_names(self.env.joint_names())
        self.observation_names = observation_names(self.joints, self.env.spec.hidden_positions)
        self.action_dim = self.env.spec.action_dim
        self.actuated = layout_joint_names(self.env.actuated_joint_names())   # the joints a plan names
        # A plan may be longer than a shortened episode (max_steps), never longer than two time limits.
        self.max_points = MAX_PLAN_EPISODES * EPISODE_STEPS + 1
        self.max_span_ns = round(MAX_PLAN_EPISODES * EPISODE_STEPS * self.env.spec.control_dt * 1e9)
        super().__init__(node, config, self.env.spec.control_dt)
        node.get_logger().info(
            f"{config.env} ({self.env.spec.gym_id}), seed {config.seed}, {config.episodes or 'unlimited'} episode(s) "
            f"of at most {config.episode_steps} steps in lockstep with the planner; joints {', '.join(self.joints)}")

    def _close_simulator(self) -> None:
        self.env.close()

    # ------------------------------------------------------------------ callbacks (executor thread)
    def _decide(self, plan: lm.TrajectoryArrays) -> Decision:
        if not plan.efforts:
            return Decision(None, "empty plan (the planner could not plan this state): zero action", "WARN")
        check_plan_layout(plan, self.actuated, self.max_span_ns)
        action, clipped = first_action(plan.efforts, self.action_dim, self.env.action_low, self.env.action_high)
        check_joint_values(plan.positions, plan.velocities)
        if clipped:
            if self._record is not None:
                self._record.clipped_actions += 1
            return Decision(action, f"applied, clipped to the action space: {np.round(action, 4).tolist()}", "WARN")
        return Decision(action, "applied")

    # ------------------------------------------------------------------ simulator thread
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
        self.clock.advance()   # a reset takes a step too: every state has its own stamp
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
                self.clock.advance()
            else:
                episode.record.plans_applied += 1
                episode.apply(decision.action)
                self.clock.advance()
        self._publish_state(episode.observation, episode.t, with_observation=False)   # where the episode ended
        return episode.result()

    def _episode_summary(self, record: EpisodeRecord) -> tuple[str, str]:
        level = "WARN" if record.fell else "OK"
        message = (f"episode {record.episode}: score {record.normalized_score:.1f} (return "
                   f"{record.episode_return:.1f}), {record.steps} steps, {'fell' if record.fell else 'did not fall'}")
        return level, message
