import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from visualization_msgs.msg import Marker

from rgg_ros.interface import messages as cv
from rgg_ros.interface.topics import level_name
from rgg_ros.planner import Plan
from rgg_ros.tasks.waypoint_tracking import interpolate_waypoints

STRIDE = 4


def make_plan(knots_xy, attribution=None, method="diffuser"):
    knots = np.concatenate([np.asarray(knots_xy, dtype=float), np.zeros((len(knots_xy), 2))], axis=1)
    waypoints = interpolate_waypoints(knots, STRIDE)
    return Plan(states=knots, waypoints=waypoints, actions=np.zeros((len(waypoints) - 1, 2)), stride=STRIDE,
                method=method, attribution=attribution)


L_SHAPE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0]]   # east, then north, then a rest


def test_path_has_one_pose_per_simulator_step_from_the_start_stamp():
    plan = make_plan(L_SHAPE)
    stamp = 1_700_000_000 * cv.NS_PER_S + 999_990_000   # crosses a second boundary after one step
    path = cv.plan_to_path(plan, "map", stamp)
    assert path.header.frame_id == "map" and cv.stamp_to_ns(path.header.stamp) == stamp
    assert len(path.poses) == len(plan.waypoints) == (len(L_SHAPE) - 1) * STRIDE + 1
    times = cv.path_times_ns(path)
    np.testing.assert_array_equal(np.diff(times), round(cv.SIMULATOR_STEP_S * cv.NS_PER_S))
    assert times[0] == stamp
    np.testing.assert_allclose(cv.path_xy(path), plan.waypoints[:, :2])
    assert all(p.header.frame_id == "map" for p in path.poses)


def test_trajectory_carries_the_same_points_with_the_planned_velocities():
    plan = make_plan(L_SHAPE)
    plan.waypoints[:, 2:] = np.arange(2 * len(plan.waypoints)).reshape(-1, 2)   # recognisable velocities
    stamp = 5 * cv.NS_PER_S
    msg = cv.plan_to_trajectory(plan, "map", stamp, "base")
    assert msg.header.frame_id == "map" and msg.joint_names == ["base"]
    times, xy, velocities = cv.trajectory_arrays(msg)
    np.testing.assert_array_equal(times, cv.path_times_ns(cv.plan_to_path(plan, "map", stamp)))
    np.testing.assert_allclose(xy, plan.waypoints[:, :2])
    np.testing.assert_allclose(velocities, plan.waypoints[:, 2:])
    assert cv.trajectory_arrays(cv.empty_trajectory("map", stamp, "base"))[1].shape == (0, 2)


def test_the_header_stamp_reads_straight_from_the_serialized_message():
    from rclpy.serialization import serialize_message

    stamp = 1_700_000_123 * cv.NS_PER_S + 456_789
    assert cv.cdr_header_stamp_ns(serialize_message(cv.plan_to_path(make_plan(L_SHAPE), "map", stamp))) == stamp


def test_poses_face_along_the_motion_and_keep_their_heading_at_rest():
    path = cv.plan_to_path(make_plan(L_SHAPE), "map", 0)
    yaw = np.array([cv.quaternion_yaw(p.pose.orientation) for p in path.poses])
    np.testing.assert_allclose(yaw[:STRIDE], 0.0, atol=1e-12)                 # moving east
    np.testing.assert_allclose(yaw[STRIDE:2 * STRIDE], math.pi / 2, atol=1e-12)  # moving north
    np.testing.assert_allclose(yaw[2 * STRIDE:], math.pi / 2, atol=1e-12)      # at rest: still north


def test_headings_of_a_path_that_starts_at_rest_or_never_moves():
    np.testing.assert_allclose(cv.headings([[0, 0], [0, 0], [0, 1]]), [math.pi / 2] * 3)
    np.testing.assert_allclose(cv.headings([[2, 2], [2, 2]]), [0.0, 0.0])
    assert cv.headings(np.zeros((0, 2))).shape == (0,)


def test_missing_attribution_becomes_zeros_labelled_unavailable():
    plan = make_plan(L_SHAPE)
    values, available = cv.plan_attribution(plan)
    assert not available and values.shape == (len(L_SHAPE) - 1,) and not values.any()
    msg = cv.attribution_to_msg(values, cv.attribution_label("diffuser", "gradcam", STRIDE, available))
    assert msg.layout.dim[0].label == "unavailable (method diffuser)"
    assert msg.layout.dim[0].size == len(msg.data) == len(L_SHAPE) - 1


def test_attribution_keeps_one_value_per_transition_and_says_what_it_is():
    plan = make_plan(L_SHAPE, attribution=np.array([0.1, 0.7, 0.2]), method="rgg+")
    values, available = cv.plan_attribution(plan)
    msg = cv.attribution_to_msg(values, cv.attribution_label("rgg+", "gradcam", STRIDE, available))
    np.testing.assert_allclose(msg.data, [0.1, 0.7, 0.2], rtol=1e-6)
    assert "gradcam" in msg.layout.dim[0].label and "rgg+" in msg.layout.dim[0].label
    with pytest.raises(ValueError, match="3 values for 2 transitions"):
        cv.plan_attribution(make_plan(L_SHAPE[:3], attribution=np.zeros(3)))


def test_markers_are_one_line_strip_through_the_knots_coloured_by_attribution():
    plan = make_plan(L_SHAPE, attribution=np.array([0.0, 1.0, 0.5]))
    values, available = cv.plan_attribution(plan)
    (marker,) = cv.plan_markers(plan, values, available, "map", 0).markers
    assert marker.type == Marker.LINE_STRIP and marker.header.frame_id == "map"
    assert len(marker.points) == len(marker.colors) == len(L_SHAPE)
    colors = [(c.r, c.g, c.b) for c in marker.colors]
    np.testing.assert_allclose(colors[0], cv.LOW_COLOR[:3], atol=1e-6)    # lowest transition: blue
    np.testing.assert_allclose(colors[1], cv.HIGH_COLOR[:3], atol=1e-6)   # highest: red
    np.testing.assert_allclose(colors[3], colors[2])                      # last knot takes the last transition
    (grey,) = cv.plan_markers(plan, np.zeros(3), False, "map", 0).markers
    assert {(c.r, c.g, c.b) for c in grey.colors} == {cv.NO_ATTRIBUTION_COLOR[:3]}


def test_diagnostics_carry_level_message_and_values_as_strings():
    msg = cv.diagnostics_msg("planner_node: plan", "maze2d-umaze", "WARN", "gap high", {"gap": 1.5, "n": 2}, 5)
    (status,) = msg.status
    assert status.level == DiagnosticStatus.WARN and level_name(status.level) == "WARN"
    assert cv.status_values(status) == {"gap": "1.5", "n": "2"}
    assert level_name(2) == "ERROR"   # rosbags deserializes the level as an int


def test_odometry_and_pose_read_back():
    from nav_msgs.msg import Odometry
    from geometry_msgs.msg import PoseStamped

    odom = Odometry()
    odom.pose.pose.position.x, odom.pose.pose.position.y = 1.0, 2.0
    odom.twist.twist.linear.x, odom.twist.twist.linear.y = 0.5, -0.5
    np.testing.assert_allclose(cv.odometry_state(odom), [1.0, 2.0, 0.5, -0.5])
    goal = PoseStamped()
    goal.pose.position.x = 3.0
    np.testing.assert_allclose(cv.pose_xy(goal), [3.0, 0.0])


def test_an_odometry_twist_is_turned_from_the_body_into_the_header_frame():
    from nav_msgs.msg import Odometry

    odom = Odometry()
    # heading 90 deg: the body's forward (x) is the header frame's y
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = math.sin(math.pi / 4), math.cos(math.pi / 4)
    odom.twist.twist.linear.x, odom.twist.twist.linear.y = 0.5, 0.2
    np.testing.assert_allclose(cv.odometry_state(odom), [0.0, 0.0, -0.2, 0.5], atol=1e-12)
