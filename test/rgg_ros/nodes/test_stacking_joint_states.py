"""planner_node with a stacking bundle and ``state_input:=joint_states``, fed as a robot stack
would: a robot driver's JointState (the arm's joints and the gripper's hold per block, other
joints beside them, any order) and a perception node's PoseArray of the blocks, paired by stamp;
the conditional task's goal order on the latched ``stacking_goal``. Default-QoS publishers."""
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Int32MultiArray
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import stacking_messages as sm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import stamp_to_ns, status_values
from rgg_ros.interface.qos import qos_profile
from rgg_ros.interface.stacking_inputs import goal_order_msg
from rgg_ros.tasks.stacking_spec import attached_flags, block_slice

JOINT_STATES_DOMAIN, CONDITIONAL_JOINT_STATES_DOMAIN = 213, 214
DEFAULT_DEPTH = 10
TIMEOUT_S = 25.0
KNOTS = 32
STEP_NS = round(10 / 240 * 1e9)
PLAN_NS = 128 * STEP_NS           # one executed plan: the next state planned is this much later
WAIT_S = 1.5                      # long enough for a plan of the tiny bundle, had one been made


def first_state(data_path) -> np.ndarray:
    from rgg_ros.domains import domain_for

    arrays, _ = domain_for("kuka-stacking").read_dataset(data_path)
    return arrays["observations"][0].astype(np.float64)


def driver_joint_state(state, stamp, drop: str | None = None) -> JointState:
    """What a robot driver publishes: the gripper joints first, a joint of its own, the arm reversed."""
    names = list(sm.ATTACH_JOINTS) + ["head_pan"] + list(reversed(sm.ARM_JOINTS))
    positions = list(attached_flags(state)) + [0.3] + list(state[:7][::-1])
    keep = [i for i, n in enumerate(names) if n != drop]
    return lm.joint_state_msg([names[i] for i in keep], [positions[i] for i in keep], [0.0] * len(keep), stamp)


def block_poses(state, stamp) -> PoseArray:
    return sm.block_poses_msg([state[block_slice(b, "pos")] for b in range(4)],
                              [state[block_slice(b, "quat")] for b in range(4)], "map", stamp)


def publish_pair_until(publish_until, drivers, cameras, joints, poses, done) -> bool:
    """Publish a state's two halves again and again, as a driver and a camera do, until ``done()``."""
    def pair_done():
        cameras.publish(poses)
        return done()
    return publish_until(drivers, joints, pair_done)


def test_joint_states_and_block_poses_paired_by_stamp_are_planned_and_a_wrong_joint_set_is_refused(
        planner_in_process, tiny_stacking_bundle, tiny_stacking_data, topic_inbox, publish_until, result_stamp):
    state = first_state(tiny_stacking_data)
    start = 1_000_000_000_000
    with planner_in_process(JOINT_STATES_DOMAIN, bundle=str(tiny_stacking_bundle),
                            state_input="joint_states") as (ros, node, client):
        arms = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        attach = topic_inbox(client, JointTrajectory, itf.PLAN_ATTACH.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        drivers = client.create_publisher(JointState, itf.JOINT_STATES.name, DEFAULT_DEPTH)
        cameras = client.create_publisher(PoseArray, itf.BLOCK_POSES.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(drivers, timeout_s=TIMEOUT_S) and wait_for_subscribers(cameras, timeout_s=TIMEOUT_S)

        # the task's first state (no goal topic: the first paired state starts the task)
        assert publish_pair_until(publish_until, drivers, cameras, driver_joint_state(state, start),
                                  block_poses(state, start), lambda: arms.stamped(start) and attach.stamped(start)
                                  and results.stamped(start, result_stamp))
        (arm,), (gripper,) = arms.stamped(start), attach.stamped(start)
        first_result = status_values(results.stamped(start, result_stamp)[0])
        # the next plan's state: joint_states alone, then block poses 5 ms off, wait; the matching ones plan
        later = start + PLAN_NS
        for _ in range(3):
            drivers.publish(driver_joint_state(state, later))
            cameras.publish(block_poses(state, later + 5_000_000))
        time.sleep(WAIT_S)
        lone_planned = arms.stamped(later)
        assert publish_until(cameras, block_poses(state, later), lambda: arms.stamped(later))
        # a state between two plans is the arm executing the last one: not planned, no result
        between = start + PLAN_NS + 40 * STEP_NS
        for _ in range(3):
            drivers.publish(driver_joint_state(state, between))
            cameras.publish(block_poses(state, between))
        time.sleep(WAIT_S)
        between_planned = arms.stamped(between) or results.stamped(between, result_stamp)
        # the third plan's state without lbr_iiwa_joint_3: refused by name, with an empty plan
        last = start + 2 * PLAN_NS
        assert publish_pair_until(publish_until, drivers, cameras, driver_joint_state(state, last, drop="lbr_iiwa_joint_3"),
                                  block_poses(state, last),
                                  lambda: arms.stamped(last) and results.stamped(last, result_stamp))
        refusal = status_values(results.stamped(last, result_stamp)[0])
        (refused_arm,) = arms.stamped(last)
    assert tuple(arm.joint_names) == sm.ARM_JOINTS and len(arm.points) == KNOTS
    assert all(len(p.positions) == len(p.velocities) == 7 for p in arm.points)
    np.testing.assert_allclose(arm.points[0].positions, state[:7], atol=1e-5)   # matched by name, not order
    assert tuple(gripper.joint_names) == sm.ATTACH_JOINTS and len(gripper.points) == KNOTS
    assert [stamp_to_ns(p.time_from_start) for p in gripper.points] == [stamp_to_ns(p.time_from_start)
                                                                         for p in arm.points]
    assert first_result[itf.PlanKeys.RESULT] == "NONE" and first_result[itf.PlanKeys.SOURCE] == "joint_states"
    assert not lone_planned and not between_planned
    assert refusal[itf.PlanKeys.RESULT] == "INVALID_INPUT" and "lbr_iiwa_joint_3" in refusal[itf.PlanKeys.REASON]
    assert refused_arm.points == []


def test_the_conditional_task_plans_with_the_goal_order_of_stacking_goal_and_refuses_a_state_without_one(
        planner_in_process, tiny_conditional_stacking_bundle, tiny_stacking_data, topic_inbox, publish_until,
        result_stamp):
    state = first_state(tiny_stacking_data)
    without, task = 2_000_000_000_000, 3_000_000_000_000
    with planner_in_process(CONDITIONAL_JOINT_STATES_DOMAIN, bundle=str(tiny_conditional_stacking_bundle),
                            env="kuka-stacking-conditional", state_input="joint_states") as (ros, node, client):
        arms = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        drivers = client.create_publisher(JointState, itf.JOINT_STATES.name, DEFAULT_DEPTH)
        cameras = client.create_publisher(PoseArray, itf.BLOCK_POSES.name, DEFAULT_DEPTH)
        goals = client.create_publisher(Int32MultiArray, itf.STACKING_GOAL.name, qos_profile(itf.STACKING_GOAL))
        for pub in (drivers, cameras, goals):
            assert wait_for_subscribers(pub, timeout_s=TIMEOUT_S)
        assert publish_pair_until(publish_until, drivers, cameras, driver_joint_state(state, without),
                                  block_poses(state, without), lambda: results.stamped(without, result_stamp))
        refusal = status_values(results.stamped(without, result_stamp)[0])
        goals.publish(goal_order_msg([2, 0, 3, 1], task))
        assert publish_pair_until(publish_until, drivers, cameras, driver_joint_state(state, task),
                                  block_poses(state, task), lambda: results.stamped(task, result_stamp))
        planned = status_values(results.stamped(task, result_stamp)[0])
        (arm,) = arms.stamped(task)
    assert refusal[itf.PlanKeys.RESULT] == "INVALID_INPUT" and "stacking_goal" in refusal[itf.PlanKeys.REASON]
    assert planned[itf.PlanKeys.RESULT] == "NONE" and len(arm.points) == KNOTS
    assert planned.get(itf.PlanKeys.GOAL) == "[2.0000, 0.0000, 3.0000, 1.0000]"
