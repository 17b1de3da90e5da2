"""planner_node over real DDS: each test on its own ROS domain."""
import math

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from nav_msgs.srv import GetPlan
from rclpy import create_node
from rclpy.parameter import Parameter

from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.interface.topics import level_name
from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
from rgg_ros.interface.qos import qos_profile
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import call_service, wait_for_subscribers, wait_until_active
from sim_bridge.envs.maze2d import D4RL_GOAL_RADIUS
from rgg_ros.interface.messages import goal_msg, odometry_msg

GET_PLAN_DOMAIN, LATE_SUBSCRIBER_DOMAIN, BAD_INPUT_DOMAIN, PARAMETER_DOMAIN = 171, 172, 173, 174
CALL_TIMEOUT_S = 30.0
ODOM_PERIOD_S = 0.05
STARTUP_TIMEOUT_S = 60.0
FAST = {"sampler": "ddim", "n_steps": 2}       # tiny random models: two denoising steps are plenty
START, GOAL = (-1.0, -1.0), (1.0, 1.0)         # open cells (3, 1) and (1, 3) of U-Maze


def get_plan_request(start=START, goal=GOAL, start_frame="map", goal_frame="map", stamp=0):
    return GetPlan.Request(start=goal_msg(start, stamp, start_frame), goal=goal_msg(goal, stamp, goal_frame))


def plan_call(client_node, request):
    client = client_node.create_client(GetPlan, itf.GET_PLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=CALL_TIMEOUT_S)
    response = call_service(client, request, CALL_TIMEOUT_S)
    assert response is not None, "get_plan did not answer"
    return response.plan


def test_get_plan_goes_from_the_start_into_the_goal_radius_with_one_attribution_per_transition(
        planner_in_process, tiny_bundle_with_gap, inbox, statuses_of):
    with planner_in_process(GET_PLAN_DOMAIN, bundle=str(tiny_bundle_with_gap), method="rgg+", n_samples=2,
                            **FAST) as (ros, node, client):
        attributions = inbox(client, itf.PLAN_ATTRIBUTION)
        diagnostics = inbox(client, itf.DIAGNOSTICS)
        path = plan_call(client, get_plan_request(stamp=7_000_000_000))
        assert path.header.frame_id == "map" and len(path.poses) > 1
        xy = cv.path_xy(path)
        np.testing.assert_allclose(xy[0], START, atol=1e-5)
        assert np.linalg.norm(xy[-1] - np.array(GOAL)) <= D4RL_GOAL_RADIUS
        np.testing.assert_array_equal(np.diff(cv.path_times_ns(path)), 10_000_000)
        assert cv.stamp_to_ns(path.poses[0].header.stamp) == 7_000_000_000

        knots = node._session.planner.config.knots
        stride = node._session.planner.config.stride
        assert len(path.poses) == (knots - 1) * stride + 1
        (attribution,) = attributions.wait()
        assert len(attribution.data) == attribution.layout.dim[0].size == knots - 1
        assert "gradcam" in attribution.layout.dim[0].label and any(v != 0 for v in attribution.data)
        (status,) = statuses_of(diagnostics.wait(lambda m: statuses_of(m)))
        values = cv.status_values(status)
        assert values[itf.PlanKeys.METHOD] == "rgg+" and math.isfinite(float(values[itf.PlanKeys.PREDICTED_GAP]))
        assert values[itf.PlanKeys.ARTIFACT_FLAG] in ("true", "false")


def test_a_goal_yields_a_plan_that_a_late_subscriber_still_receives(tiny_bundle, tmp_path, inbox, statuses_of):
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, {"bundle": str(tiny_bundle), **FAST},
                          LATE_SUBSCRIBER_DOMAIN, tmp_path / "planner_node.log")
    with spinning_context(LATE_SUBSCRIBER_DOMAIN) as ros, planner:
        robot = ros.add(create_node("robot", context=ros.context))
        diagnostics = inbox(robot, itf.DIAGNOSTICS)
        assert wait_until_active(robot, itf.PLANNER_NODE_NAME, STARTUP_TIMEOUT_S, alive=lambda: planner.running), \
            planner.log_tail()
        odom_pub = robot.create_publisher(Odometry, itf.ODOM.name, qos_profile(itf.ODOM))
        goal_pub = robot.create_publisher(PoseStamped, itf.GOAL_POSE.name, qos_profile(itf.GOAL_POSE))
        assert wait_for_subscribers(odom_pub, timeout_s=CALL_TIMEOUT_S) and wait_for_subscribers(goal_pub, timeout_s=CALL_TIMEOUT_S)
        stamp = robot.get_clock().now().nanoseconds
        # Odometry keeps coming, as from a robot (the planner reads it best-effort).
        odom = odometry_msg([*START, 0.0, 0.0], stamp, "map", "base_link")
        robot.create_timer(ODOM_PERIOD_S, lambda: odom_pub.publish(odom))
        goal_pub.publish(goal_msg(GOAL, stamp, "map"))
        (status,) = statuses_of(diagnostics.wait(lambda m: statuses_of(m), STARTUP_TIMEOUT_S))
        assert level_name(status.level) == "OK", status.message

        late = ros.add(create_node("late_listener", context=ros.context))   # joins after the plan went out
        (path,) = inbox(late, itf.PLAN).wait()
        assert cv.stamp_to_ns(path.header.stamp) == stamp
        np.testing.assert_allclose(cv.path_xy(path)[0], START, atol=1e-5)
        np.testing.assert_allclose(cv.path_xy(path)[-1], GOAL, atol=1e-5)
    assert planner.returncode == 0, planner.log_tail()   # SIGINT: a clean shutdown


BAD_REQUESTS = [
    ({"start": (math.nan, -1.0)}, "start contains NaN"),
    ({"goal": (1.0, math.inf)}, "goal contains NaN or inf"),
    ({"goal_frame": "odom"}, "goal is in frame 'odom'"),
    ({"start_frame": ""}, "start is in frame ''"),
    ({"start": (9.0, 0.0)}, "start [9.0, 0.0] is outside the map"),
    ({"goal": (0.0, -7.0)}, "goal [0.0, -7.0] is outside the map"),
    ({"start": (0.0, 0.0)}, "start [0.0, 0.0] is inside a wall"),
    ({"goal": (0.0, 0.0)}, "goal [0.0, 0.0] is inside a wall"),
]


def test_every_bad_input_gets_an_empty_plan_and_error_diagnostics_and_the_node_keeps_serving(
        planner_in_process, tiny_bundle, inbox, statuses_of):
    with planner_in_process(BAD_INPUT_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        diagnostics = inbox(client, itf.DIAGNOSTICS)
        plans = inbox(client, itf.PLAN)
        n = 0
        for kw, reason in BAD_REQUESTS:
            assert plan_call(client, get_plan_request(**kw)).poses == [], reason
            n += 1
            status = statuses_of(diagnostics.wait(lambda m: len(statuses_of(m)) >= n))[-1]
            assert level_name(status.level) == "ERROR" and reason in status.message
            assert reason in cv.status_values(status)[itf.PlanKeys.REASON]
            assert len(plan_call(client, get_plan_request()).poses) > 1   # the next valid request is served
            n += 1
            assert level_name(statuses_of(diagnostics.wait(lambda m: len(statuses_of(m)) >= n))[-1].level) == "OK"

        # A goal on the topic in another frame: followers get an empty plan, the log and diagnostics say why.
        goal_pub = client.create_publisher(PoseStamped, itf.GOAL_POSE.name, qos_profile(itf.GOAL_POSE))
        assert wait_for_subscribers(goal_pub, timeout_s=CALL_TIMEOUT_S)
        goal_pub.publish(goal_msg(GOAL, 0, "odom"))
        empty = plans.wait(lambda m: any(not p.poses for p in m))[-1]
        assert empty.poses == []
        status = statuses_of(diagnostics.wait(lambda m: len(statuses_of(m)) > n))[-1]
        assert level_name(status.level) == "ERROR" and "goal is in frame 'odom'" in status.message
        assert len(plan_call(client, get_plan_request()).poses) > 1


def test_parameters_are_checked_when_set(planner_in_process, tiny_bundle):
    with planner_in_process(PARAMETER_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        refused = node.set_parameters([Parameter("method", value="rgg")])[0]
        assert not refused.successful and "deactivate and clean up" in refused.reason
        assert not node.set_parameters([Parameter("gap_threshold", value=-1.0)])[0].successful
        assert not node.set_parameters([Parameter("attribution", value="lime")])[0].successful
        assert node.set_parameters([Parameter("gap_threshold", value=2.5)])[0].successful
        assert node._settings().gap_threshold == 2.5
