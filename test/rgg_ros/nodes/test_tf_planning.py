"""planner_node and TF over real DDS: a start from /tf alone, odometry in odom, goals without a frame."""
import math

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from nav_msgs.srv import GetPlan
from tf2_msgs.msg import TFMessage

from rgg_ros.harness.ros_waits import call_service, wait_for_subscribers
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile
from rgg_ros.interface.topics import PlanKeys, PlanResultCode
from rgg_ros.interface.transforms import Transform
from sim_bridge.nodes.tf_publisher import transform_msg

TF_ONLY_DOMAIN, ODOM_FRAME_DOMAIN = 200, 201
FAST = {"sampler": "ddim", "n_steps": 2}
GOAL = (1.0, 1.0)                        # open cells of U-Maze; the robot is at (-1, -1)
S = 1_000_000_000
TIMEOUT_S = 30.0
# odom's origin at (-1, -2) in map, its x axis along map's y: odom (1, 0) is map (-1, -1)
MAP_TO_ODOM = Transform.planar(-1.0, -2.0, math.pi / 2)


def plan_call(client_node, request):
    client = client_node.create_client(GetPlan, itf.GET_PLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=TIMEOUT_S)
    response = call_service(client, request, TIMEOUT_S)
    assert response is not None, "get_plan did not answer"
    return response.plan


def result_for(results, stamp: int) -> dict:
    """The plan_result values of the request whose goal was stamped ``stamp``."""
    def of(msgs):
        return [v for v in map(cv.status_values, msgs) if int(v[PlanKeys.GOAL_STAMP]) == stamp]
    return of(results.wait(lambda msgs: of(msgs), TIMEOUT_S))[-1]


def start_of(values: dict) -> np.ndarray:
    return np.array([float(v) for v in values[PlanKeys.START].strip("[]").split(",")])


def tf_publishers(node):
    static = node.create_publisher(TFMessage, itf.TF_STATIC.name, qos_profile(itf.TF_STATIC))
    dynamic = node.create_publisher(TFMessage, itf.TF.name, qos_profile(itf.TF))
    assert wait_for_subscribers(static, timeout_s=TIMEOUT_S) and wait_for_subscribers(dynamic, timeout_s=TIMEOUT_S)
    return static, dynamic


def test_without_odometry_the_start_is_the_tf_pose_and_without_tf_a_tf_error_names_the_frames(
        planner_in_process, tiny_bundle, inbox):
    with planner_in_process(TF_ONLY_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        results, plans = inbox(client, itf.PLAN_RESULT), inbox(client, itf.PLAN)
        # nothing on /tf or odom: GetPlan's unset start cannot be had
        assert plan_call(client, GetPlan.Request(start=PoseStamped(), goal=cv.goal_msg(GOAL, 11, "map"))).poses == []
        refused = result_for(results, 11)
        assert int(refused[PlanKeys.CODE]) == PlanResultCode.TF_ERROR
        assert "no transform map -> base_link" in refused[PlanKeys.REASON]

        static, dynamic = tf_publishers(client)
        static.publish(TFMessage(transforms=[transform_msg("map", "odom", S, MAP_TO_ODOM)]))
        base = transform_msg("odom", "base_link", 5 * S, Transform.planar(1.0, 0.0, 0.4))
        client.create_timer(0.05, lambda: dynamic.publish(TFMessage(transforms=[base])))
        path = plan_call(client, GetPlan.Request(start=PoseStamped(), goal=cv.goal_msg(GOAL, 12, "map")))
        assert len(path.poses) > 1, result_for(results, 12)[PlanKeys.REASON]
        np.testing.assert_allclose(cv.path_xy(path)[0], [-1.0, -1.0], atol=1e-5)
        assert cv.stamp_to_ns(path.header.stamp) == 5 * S      # the transform's time

        # a goal on the topic with an empty frame ('ros2 topic pub' sends one) is in the planner's frame
        goal_pub = client.create_publisher(PoseStamped, itf.GOAL_POSE.name, qos_profile(itf.GOAL_POSE))
        assert wait_for_subscribers(goal_pub, timeout_s=TIMEOUT_S)
        goal_pub.publish(cv.goal_msg(GOAL, 13, ""))
        planned = result_for(results, 13)
        assert int(planned[PlanKeys.CODE]) == PlanResultCode.NONE, planned.get(PlanKeys.REASON)
        np.testing.assert_allclose(start_of(planned), [-1.0, -1.0, 0.0, 0.0], atol=1e-4)
        latest = plans.wait(lambda msgs: any(cv.stamp_to_ns(m.header.stamp) == 5 * S and m.poses for m in msgs))
        np.testing.assert_allclose(cv.path_xy(latest[-1])[-1], GOAL, atol=1e-5)


def test_odometry_in_odom_is_moved_into_map_and_its_body_twist_turned(
        planner_in_process, tiny_bundle, inbox, publish_until):
    with planner_in_process(ODOM_FRAME_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        results, trajectories = inbox(client, itf.PLAN_RESULT), inbox(client, itf.PLAN_TRAJECTORY)
        static, _ = tf_publishers(client)
        static.publish(TFMessage(transforms=[transform_msg("map", "odom", S, MAP_TO_ODOM)]))
        # base_link at odom (1, 0), turned 90 deg in odom (180 deg in map), moving forward at 0.2:
        # in odom along +y, in map along -x
        stamp = 7 * S
        odom = cv.odometry_msg([1.0, 0.0, 0.2, 0.0], stamp, "odom", "base_link", yaw=math.pi / 2)
        odom_pub = client.create_publisher(Odometry, itf.ODOM.name, qos_profile(itf.ODOM))
        goal_pub = client.create_publisher(PoseStamped, itf.GOAL_POSE.name, qos_profile(itf.GOAL_POSE))
        assert wait_for_subscribers(odom_pub, timeout_s=TIMEOUT_S) and wait_for_subscribers(goal_pub,
                                                                                           timeout_s=TIMEOUT_S)
        odom_pub.publish(odom)
        goal_pub.publish(cv.goal_msg(GOAL, stamp, "map"))
        assert publish_until(odom_pub, odom, lambda: bool(results.messages))
        planned = result_for(results, stamp)
        assert int(planned[PlanKeys.CODE]) == PlanResultCode.NONE, planned.get(PlanKeys.REASON)
        np.testing.assert_allclose(start_of(planned), [-1.0, -1.0, -0.2, 0.0], atol=1e-4)
        (trajectory, *_) = trajectories.wait(lambda msgs: any(m.points for m in msgs), TIMEOUT_S)
        _, xy, velocity = cv.trajectory_arrays(trajectory)
        np.testing.assert_allclose(xy[0], [-1.0, -1.0], atol=1e-5)
        np.testing.assert_allclose(velocity[0], [-0.2, 0.0], atol=1e-4)
