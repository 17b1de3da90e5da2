"""sim_bridge_node with a locomotion env: lockstep stepping driven by a test planner over DDS."""
import json
import threading

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile
from rgg_ros.tasks.locomotion_spec import normalized_score
from sim_bridge.envs.locomotion import LocomotionEnv
from sim_bridge.sim_clock import SIM_EPOCH_NS

LOCOMOTION_BRIDGE_DOMAIN = 167
STEPS = 3
HOPPER_JOINTS = lm.JointLayout(("thigh", "leg", "foot"), (2, 3, 4), (8, 9, 10))
HORIZON = 4
DT = 0.008
TIMEOUT_S = 20.0


def ros_node(name, context):
    import rclpy

    return rclpy.create_node(name, context=context)


def plan_for(observation: lm.LabelledObservation, actions: np.ndarray) -> JointTrajectory:
    states = np.repeat(observation.values[None], HORIZON, 0)
    return lm.plan_joint_trajectory(states, actions, HOPPER_JOINTS, DT, "map", observation.stamp_ns)


def bridge_node(ros, **params):
    from sim_bridge.nodes.sim_bridge_node import SimBridgeNode

    node = SimBridgeNode(context=ros.context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    ros.add(node)
    return node


def test_the_bridge_applies_each_plans_first_action_refuses_bad_plans_and_ends_the_episode(topic_inbox):
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-0.5, 0.5, (HORIZON, 3)) for _ in range(STEPS)]
    actions[1][0, 0] = 7.0   # out of the action space: clipped to 1 and reported
    with spinning_context(LOCOMOTION_BRIDGE_DOMAIN) as ros:
        client = ros.add(ros_node("test_planner", ros.context))
        diagnostics = topic_inbox(client, DiagnosticArray,
                            itf.DIAGNOSTICS.name, qos_profile(itf.DIAGNOSTICS))
        episodes = topic_inbox(client, String, itf.EPISODE.name, qos_profile(itf.EPISODE))
        joint_states = topic_inbox(client, JointState, itf.JOINT_STATES.name,
                             qos_profile(itf.JOINT_STATES))
        plans = client.create_publisher(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, qos_profile(itf.PLAN_JOINT_TRAJECTORY))
        seen, lock, step = set(), threading.Lock(), [0]

        def on_observation(msg):
            obs = lm.observation_from_msg(msg)
            with lock:
                if obs.stamp_ns in seen:   # a repeat of a state already answered
                    return
                seen.add(obs.stamp_ns)
                t = step[0]
                step[0] += 1
            if t == 0:   # three malformed plans first: refused, and the step keeps waiting
                threading.Thread(target=bad_plans_then_a_good_one, args=(obs,), daemon=True).start()
            else:
                plans.publish(plan_for(obs, actions[t]))

        def refusals(msgs):
            return [s for a in msgs for s in a.status
                    if s.name == itf.FOLLOW_STATUS_NAME and itf.level_name(s.level) == "ERROR"]

        def bad_plans_then_a_good_one(obs):
            # One at a time: the bridge keeps the newest plan only (depth 1), as a follower should.
            nan = plan_for(obs, actions[0])
            nan.points[1].effort = [float("nan")] * 3
            short = plan_for(obs, actions[0])
            short.points[0].effort = [0.1, 0.2]
            truncated = b"\x00\x01\x00\x00\x07\x00"    # raw bytes no message reads from
            for n, bad in enumerate((nan, short, truncated), start=1):
                plans.publish(bad)
                diagnostics.wait(lambda m: len(refusals(m)) >= n)
            plans.publish(plan_for(obs, actions[0]))

        client.create_subscription(Float32MultiArray, itf.OBSERVATION.name,
                                   on_observation, qos_profile(itf.OBSERVATION))
        node = bridge_node(ros, env="hopper-medium", max_steps=STEPS, episodes=1, min_subscribers=1,
                           step_timeout=TIMEOUT_S)
        assert wait_for_subscribers(plans, timeout_s=TIMEOUT_S)
        node.start()
        try:
            (msg,) = episodes.wait(timeout_s=TIMEOUT_S)
            record = json.loads(msg.data)
            diags = diagnostics.wait(lambda m: len([s for a in m for s in a.status
                                                    if s.name == itf.FOLLOW_STATUS_NAME]) >= 4)
            states = joint_states.wait(lambda m: len(m) >= STEPS + 1)
        finally:
            node.stop()
    assert record["steps"] == STEPS and record["plans_applied"] == STEPS and record["zero_actions"] == 0
    assert record["refused_plans"] == 3 and record["clipped_actions"] == 1
    follow = [s for a in diags for s in a.status if s.name == itf.FOLLOW_STATUS_NAME]
    refused = [s.message for s in follow if itf.level_name(s.level) == "ERROR"]
    assert any("NaN" in m for m in refused) and any("2 torques" in m for m in refused)
    assert any("refused: malformed message (" in m for m in refused)
    assert any("clipped" in s.message for s in follow if itf.level_name(s.level) == "WARN")

    # The episode is the simulator's own under the first planned actions (clipped).
    env = LocomotionEnv("hopper")
    env.reset(0)
    ret = sum(env.step(np.clip(a[0], -1, 1)).reward for a in actions)
    env.close()
    assert abs(record["episode_return"] - ret) < 1e-9
    assert abs(record["normalized_score"] - normalized_score("hopper", ret)) < 1e-9
    names, positions, velocities, _ = lm.joint_state_arrays(states[0])
    assert names == ("root_x", "root_z", "root_angle", "thigh", "leg", "foot") and len(positions) == len(velocities) == 6
    # Stamped with the simulator's time: one 8 ms control step apart, however long a plan took.
    stamps = [lm.joint_state_arrays(m)[3] for m in states[:STEPS + 1]]
    assert np.all(np.diff(stamps) == round(DT * 1e9)) and stamps[0] == SIM_EPOCH_NS + round(DT * 1e9)


@pytest.mark.parametrize("env", ["hopper-medium", "walker2d-medium", "halfcheetah-medium-replay"])
def test_without_plans_the_bridge_applies_zero_actions_and_says_so(env, topic_inbox):
    with spinning_context(LOCOMOTION_BRIDGE_DOMAIN + 1) as ros:
        client = ros.add(ros_node("test_listener", ros.context))
        diagnostics = topic_inbox(client, DiagnosticArray, itf.DIAGNOSTICS.name,
                            qos_profile(itf.DIAGNOSTICS))
        episodes = topic_inbox(client, String, itf.EPISODE.name, qos_profile(itf.EPISODE))
        client.create_subscription(Float32MultiArray, itf.OBSERVATION.name, lambda msg: None,
                                   qos_profile(itf.OBSERVATION))   # a planner that never answers
        client.create_subscription(JointState, itf.JOINT_STATES.name, lambda msg: None, qos_profile(itf.JOINT_STATES))
        node = bridge_node(ros, env=env, max_steps=2, episodes=1, min_subscribers=1,
                           plan_timeout=0.3, step_timeout=0.3)
        node.start()
        try:
            record = json.loads(episodes.wait(timeout_s=TIMEOUT_S)[0].data)
            diags = diagnostics.wait(lambda m: len([s for a in m for s in a.status
                                                    if s.name == itf.STEP_STATUS_NAME]) >= 2)
        finally:
            node.stop()
    assert record["steps"] == 2 and record["zero_actions"] == 2 and record["plans_applied"] == 0
    assert record["env"] == env
    steps = [s for a in diags for s in a.status if s.name == itf.STEP_STATUS_NAME]
    assert all(itf.level_name(s.level) == "WARN" and "zero action" in s.message for s in steps)


def test_an_empty_plan_for_the_state_means_no_plan_a_zero_action_at_once(topic_inbox):
    with spinning_context(LOCOMOTION_BRIDGE_DOMAIN + 2) as ros:
        client = ros.add(ros_node("test_planner", ros.context))
        diagnostics = topic_inbox(client, DiagnosticArray, itf.DIAGNOSTICS.name, qos_profile(itf.DIAGNOSTICS))
        episodes = topic_inbox(client, String, itf.EPISODE.name, qos_profile(itf.EPISODE))
        client.create_subscription(JointState, itf.JOINT_STATES.name, lambda msg: None, qos_profile(itf.JOINT_STATES))
        plans = client.create_publisher(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name,
                                        qos_profile(itf.PLAN_JOINT_TRAJECTORY))
        client.create_subscription(
            Float32MultiArray, itf.OBSERVATION.name,
            lambda msg: plans.publish(lm.empty_joint_trajectory(HOPPER_JOINTS, "map",
                                                                lm.observation_from_msg(msg).stamp_ns)),
            qos_profile(itf.OBSERVATION))
        node = bridge_node(ros, env="hopper-medium", max_steps=1, episodes=1, min_subscribers=1,
                           plan_timeout=TIMEOUT_S)
        assert wait_for_subscribers(plans, timeout_s=TIMEOUT_S)
        node.start()
        try:
            record = json.loads(episodes.wait()[0].data)
            diags = diagnostics.wait(lambda m: any(s.name == itf.FOLLOW_STATUS_NAME for a in m for s in a.status))
        finally:
            node.stop()
    assert record["steps"] == 1 and record["zero_actions"] == 1 and record["plans_applied"] == 0
    (status,) = [s for a in diags for s in a.status if s.name == itf.FOLLOW_STATUS_NAME]
    assert itf.level_name(status.level) == "WARN" and "empty plan" in status.message
