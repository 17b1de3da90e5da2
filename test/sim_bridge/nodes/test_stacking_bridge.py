"""sim_bridge_node with env kuka-stacking: plan-by-plan execution driven by a test planner over DDS
(an outside node with default QoS), here the scripted demonstrator's own moves as plans: the arm's
part on plan_joint_trajectory, the gripper's on plan_attach, paired by stamp in either order."""
import json
import threading

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Int32MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import stacking_messages as sm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile
from rgg_ros.interface.stacking_inputs import goal_from_msg
from rgg_ros.tasks.stacking_spec import state_names
from sim_bridge.stacking_lockstep import PLAN_STEPS, control_dt

STACKING_BRIDGE_DOMAIN = 150
DEFAULT_DEPTH = 10
STATES_DEPTH = 500
STRIDE = 4
TIMEOUT_S = 30.0


def follow_statuses(msgs, level=None):
    return [s for a in msgs for s in a.status if s.name == itf.FOLLOW_STATUS_NAME
            and (level is None or itf.level_name(s.level) == level)]


def test_the_demonstrators_moves_as_plans_build_a_tower_and_bad_plans_are_refused(topic_inbox):
    import rclpy
    from sim_bridge.data.stacking_datasets import DemoRun, collect_chunk, demo_seed
    from sim_bridge.nodes.sim_bridge_node import SimBridgeNode

    demo = collect_chunk(DemoRun(demos=1, seed=0, per_chunk=1), 0)["observations"].astype(np.float64)
    moves = [demo[k * PLAN_STEPS:(k + 1) * PLAN_STEPS + 1:STRIDE] for k in range(3)]   # 33 knots each
    dt = control_dt()
    with spinning_context(STACKING_BRIDGE_DOMAIN) as ros:
        client = ros.add(rclpy.create_node("test_planner", context=ros.context))
        diagnostics = topic_inbox(client, DiagnosticArray, itf.DIAGNOSTICS.name)
        episodes = topic_inbox(client, String, itf.EPISODE.name)
        # default QoS (reliable, volatile), deep enough to keep all of a plan's 128 states
        joint_states = topic_inbox(client, JointState, itf.JOINT_STATES.name, STATES_DEPTH)
        blocks = topic_inbox(client, PoseArray, itf.BLOCK_POSES.name, STATES_DEPTH)
        plans = client.create_publisher(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, DEFAULT_DEPTH)
        grippers = client.create_publisher(JointTrajectory, itf.PLAN_ATTACH.name, DEFAULT_DEPTH)
        goals = topic_inbox(client, Int32MultiArray, itf.STACKING_GOAL.name, qos_profile(itf.STACKING_GOAL))
        seen, lock, observations = set(), threading.Lock(), []

        def on_observation(msg):
            obs = lm.observation_from_msg(msg)
            with lock:
                if obs.stamp_ns in seen:   # the bridge repeats a state while it waits
                    return
                seen.add(obs.stamp_ns)
                observations.append(obs)
                k = len(observations) - 1
            threading.Thread(target=answer, args=(k, obs), daemon=True).start()

        def answer(k, obs):
            knots = moves[k].copy()
            knots[0] = obs.values
            good = sm.plan_joint_trajectory(knots, STRIDE, dt, "map", obs.stamp_ns)
            attach = sm.attach_trajectory(knots, STRIDE, dt, "map", obs.stamp_ns)
            if k == 0:   # malformed arm plans first: refused one by one, alone, and the bridge keeps waiting
                nan = sm.plan_joint_trajectory(knots, STRIDE, dt, "map", obs.stamp_ns)
                nan.points[3].positions = [float("nan")] * 7
                renamed = sm.plan_joint_trajectory(knots, STRIDE, dt, "map", obs.stamp_ns)
                renamed.joint_names = [f"joint_{j}" for j in range(7)]
                for n, bad in enumerate((nan, renamed), start=1):
                    plans.publish(bad)
                    diagnostics.wait(lambda m: len(follow_statuses(m, "ERROR")) >= n)
            if k == 1:   # the arm's part first: the bridge waits for the gripper's
                plans.publish(good)
                threading.Event().wait(0.5)
                grippers.publish(attach)
            else:
                grippers.publish(attach)
                plans.publish(good)

        client.create_subscription(Float32MultiArray, itf.OBSERVATION.name, on_observation, DEFAULT_DEPTH)
        node = SimBridgeNode(context=ros.context, parameter_overrides=[
            Parameter("env", value="kuka-stacking"), Parameter("episodes", value=1),
            Parameter("seed", value=demo_seed(0, 0)), Parameter("min_subscribers", value=1)])
        ros.add(node)
        assert wait_for_subscribers(plans, timeout_s=TIMEOUT_S)
        node.start()
        try:
            (msg,) = episodes.wait(timeout_s=2 * TIMEOUT_S)
            record = json.loads(msg.data)
            def every_state(msgs):
                return len({lm.stamp_to_ns(m.header.stamp) for m in msgs}) >= 3 * PLAN_STEPS + 1

            states = joint_states.wait(every_state)
            poses = blocks.wait(every_state)
            diags = diagnostics.wait(lambda m: len(follow_statuses(m)) >= 5)
        finally:
            node.stop()
    assert record["tower_height"] == 3 and record["normalized_score"] == 100.0 and record["episode_return"] == 3
    assert record["steps"] == 3 * PLAN_STEPS and record["plans_applied"] == 3 and record["refused_plans"] == 2
    assert record["held_plans"] == 0 and len(record["goal_order"]) == 4
    # three observations, at steps 0, 128, 256, labelled with the domain's names
    assert [o.step for o in observations] == [0, PLAN_STEPS, 2 * PLAN_STEPS]
    assert all(o.names == state_names() for o in observations)
    # joint_states: the 7 iiwa joints and the gripper's hold per block, every control step (and the
    # start), stamped as the observation; a hold shows while the arm carries a block
    # a state the bridge waits on goes out again every 0.25 s (the second plan's gripper part came late)
    repeated = len(states) - len({lm.stamp_to_ns(s.header.stamp) for s in states})
    states = list({lm.stamp_to_ns(s.header.stamp): s for s in states}.values())
    poses = list({lm.stamp_to_ns(p.header.stamp): p for p in poses}.values())
    assert len(states) == 3 * PLAN_STEPS + 1 and repeated >= 1
    assert all(tuple(s.name) == sm.ARM_JOINTS + sm.ATTACH_JOINTS and len(s.position) == len(s.velocity) == 11
               for s in states)
    stamps = [lm.stamp_to_ns(s.header.stamp) for s in states]
    assert [o.stamp_ns for o in observations] == [stamps[0], stamps[PLAN_STEPS], stamps[2 * PLAN_STEPS]]
    np.testing.assert_allclose(states[0].position[:7], observations[0].values[:7], atol=1e-5)
    held = np.array([s.position[7:] for s in states])
    assert set(np.unique(held)) == {0.0, 1.0} and held.sum(axis=1).max() == 1
    # the episode's goal (empty: any tower), stamped with its first state
    (goal,) = goals.messages
    assert goal_from_msg(goal).order.tolist() == [] and goal_from_msg(goal).stamp_ns == stamps[0]
    # block_poses with the same stamps; the last shows the tower: three blocks above the lowest
    assert [lm.stamp_to_ns(p.header.stamp) for p in poses] == stamps
    positions, quaternions, _ = sm.block_poses_arrays(poses[-1])
    assert positions.shape == (4, 3) and np.allclose(np.linalg.norm(quaternions, axis=1), 1, atol=1e-4)
    assert np.ptp(positions[:, 2]) > 0.15
    errors = [s.message for s in follow_statuses(diags, "ERROR")]
    assert "NaN" in errors[0] and "joint_names" in errors[1]
    assert len(follow_statuses(diags, "OK")) == 3 and record["clipped_targets"] == 0


def test_the_conditional_task_labels_its_goal_order_and_an_empty_plan_ends_the_episode(topic_inbox):
    import rclpy
    from sim_bridge.nodes.sim_bridge_node import SimBridgeNode

    with spinning_context(STACKING_BRIDGE_DOMAIN + 1) as ros:
        client = ros.add(rclpy.create_node("test_planner", context=ros.context))
        episodes = topic_inbox(client, String, itf.EPISODE.name)
        diagnostics = topic_inbox(client, DiagnosticArray, itf.DIAGNOSTICS.name)
        states = topic_inbox(client, JointState, itf.JOINT_STATES.name)   # the bridge starts once every topic has a reader
        goals = topic_inbox(client, Int32MultiArray, itf.STACKING_GOAL.name, qos_profile(itf.STACKING_GOAL))
        topic_inbox(client, PoseArray, itf.BLOCK_POSES.name)
        plans = client.create_publisher(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, DEFAULT_DEPTH)
        observations = []

        def on_observation(msg):
            obs = lm.observation_from_msg(msg)
            observations.append(obs)
            plans.publish(sm.empty_joint_trajectory("map", obs.stamp_ns))   # "I cannot plan this state"

        client.create_subscription(Float32MultiArray, itf.OBSERVATION.name, on_observation, DEFAULT_DEPTH)
        node = SimBridgeNode(context=ros.context, parameter_overrides=[
            Parameter("env", value="kuka-stacking-conditional"), Parameter("episodes", value=1),
            Parameter("min_subscribers", value=1)])
        ros.add(node)
        assert wait_for_subscribers(plans, timeout_s=TIMEOUT_S)
        node.start()
        try:
            (msg,) = episodes.wait()
            diags = diagnostics.wait(lambda m: follow_statuses(m, "WARN"))
        finally:
            node.stop()
    record = json.loads(msg.data)
    assert record["planner_refused"] and record["steps"] == 0 and record["plans_applied"] == 0
    assert sorted(record["goal_order"]) == [0, 1, 2, 3]
    assert observations[0].goal.tolist() == record["goal_order"] and observations[0].step == 0
    # the goal order on stacking_goal too, stamped with the episode's first state
    goal = goal_from_msg(goals.wait()[0])
    assert goal.order.tolist() == record["goal_order"] and goal.stamp_ns == observations[0].stamp_ns
    assert lm.stamp_to_ns(states.wait()[0].header.stamp) == goal.stamp_ns
    assert "episode ends here" in follow_statuses(diags, "WARN")[0].message
