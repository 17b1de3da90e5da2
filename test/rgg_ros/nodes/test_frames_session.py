"""Starts and goals of other frames through TF, and the start from TF, in a PlanningSession (no ROS)."""
import math
import time

import numpy as np
import pytest

from rgg_ros.interface.topics import PlanResultCode
from rgg_ros.nodes.latest_state import LatestState, StampedState
from rgg_ros.nodes.planning_session import PlanningSession, PlanRequest, RuntimeSettings
from rgg_ros.planner_config import PlannerConfig, SamplerConfig
from rgg_ros.planner_factory import make_planner
from rgg_ros.interface.tf_buffer import StampedTransform, TransformBuffer
from rgg_ros.interface.transforms import Transform

START_XY, GOAL = np.array([-1.0, -1.0]), np.array([1.0, 1.0])   # open cells of U-Maze
S = 1_000_000_000


@pytest.fixture(scope="module")
def diffuser(tiny_bundle):
    planner = make_planner(tiny_bundle, PlannerConfig(method="diffuser", sampler=SamplerConfig("ddim", 2)))
    return PlanningSession(planner, "tiny", fresh_state_timeout_s=0.05)


def goal_request(**kw):
    base = dict(source="goal_pose", goal=GOAL, goal_frame="map", goal_stamp_ns=0, received_s=time.perf_counter(),
                plan_id=1)
    return PlanRequest(**(base | kw))


def turned_odom() -> TransformBuffer:
    """odom's origin at (-1, -2) in map, its x axis along map's y (yaw 90 deg): odom (1, 0) is map (-1, -1)."""
    tf = TransformBuffer()
    tf.add(StampedTransform("map", "odom", 0, Transform.planar(-1.0, -2.0, math.pi / 2)), static=True)
    return tf


def test_odometry_in_odom_is_moved_and_its_velocity_turned_into_map(diffuser):
    states = LatestState()
    states.update(StampedState(np.array([1.0, 0.0, 0.3, 0.1]), "odom", 7 * S, "odom"))
    outcome = diffuser.solve(goal_request(goal_stamp_ns=7 * S), RuntimeSettings(), states, tf=turned_odom())
    assert outcome.ok, outcome.error
    # (0.3, 0.1) turned by 90 deg: (-0.1, 0.3)
    np.testing.assert_allclose(outcome.plan.states[0], [-1.0, -1.0, -0.1, 0.3], atol=1e-5)
    assert outcome.request.start_frame == "map" and outcome.stamp_ns == 7 * S


def test_a_goal_in_odom_and_a_goal_with_an_empty_frame(diffuser):
    states = LatestState()
    states.update(StampedState(np.array([*START_XY, 0.0, 0.0]), "map", 0, "odom"))
    # map (1, 1) is odom (3, -2): x_map = -1 - y_odom, y_map = -2 + x_odom
    in_odom = diffuser.solve(goal_request(goal=np.array([3.0, -2.0]), goal_frame="odom"), RuntimeSettings(), states,
                             tf=turned_odom())
    assert in_odom.ok, in_odom.error
    np.testing.assert_allclose(in_odom.request.goal, GOAL, atol=1e-12)
    unnamed = diffuser.solve(goal_request(goal_frame=""), RuntimeSettings(), states, tf=turned_odom())
    assert unnamed.ok, unnamed.error
    np.testing.assert_allclose(unnamed.request.goal, GOAL)


def test_without_odometry_the_start_is_the_tf_pose(diffuser):
    tf = turned_odom()
    tf.add(StampedTransform("odom", "base_link", 4 * S, Transform.planar(1.0, 0.0, 0.3)))
    outcome = diffuser.solve(goal_request(goal_stamp_ns=4 * S), RuntimeSettings(), LatestState(), tf=tf)
    assert outcome.ok, outcome.error
    np.testing.assert_allclose(outcome.plan.states[0], [-1.0, -1.0, 0.0, 0.0], atol=1e-5)
    assert outcome.stamp_ns == 4 * S


def test_start_from_tf_takes_the_tf_pose_and_the_odometry_velocity(diffuser):
    tf = turned_odom()
    tf.add(StampedTransform("odom", "base_link", 4 * S, Transform.planar(1.0, 0.0, 0.0)))
    states = LatestState()
    states.update(StampedState(np.array([5.0, 5.0, 0.2, 0.0]), "odom", 4 * S, "odom"))   # a pose TF overrides
    outcome = diffuser.solve(goal_request(goal_stamp_ns=4 * S), RuntimeSettings(start_from_tf=True), states, tf=tf)
    assert outcome.ok, outcome.error
    np.testing.assert_allclose(outcome.plan.states[0], [-1.0, -1.0, 0.0, 0.2], atol=1e-5)


def test_no_odometry_and_no_transform_is_a_tf_error_naming_the_frames(diffuser):
    outcome = diffuser.solve(goal_request(), RuntimeSettings(robot_base_frame="base_footprint"), LatestState(),
                             tf=TransformBuffer())
    assert outcome.code == PlanResultCode.TF_ERROR
    assert "no transform map -> base_footprint" in outcome.error and "no start state" in outcome.error


def test_a_frame_tf_cannot_connect_is_a_tf_error_naming_the_missing_transform(diffuser):
    outcome = diffuser.solve(goal_request(goal_frame="utm"), RuntimeSettings(), LatestState(), tf=turned_odom())
    assert outcome.code == PlanResultCode.TF_ERROR
    assert "goal is in frame 'utm', the planner plans in 'map': no transform map <- utm" in outcome.error
    assert "source frame 'utm' does not exist" in outcome.error


def test_odometry_older_than_the_transforms_by_more_than_the_tolerance_is_refused(diffuser):
    tf = TransformBuffer()
    tf.add(StampedTransform("map", "odom", 10 * S, Transform.planar(0.0, 0.0, 0.0)))   # dynamic: one stamp
    states = LatestState()
    states.update(StampedState(np.array([*START_XY, 0.0, 0.0]), "odom", 9 * S, "odom"))
    refused = diffuser.solve(goal_request(goal_stamp_ns=9 * S), RuntimeSettings(), states, tf=tf)
    assert refused.code == PlanResultCode.TF_ERROR and "extrapolation into the past" in refused.error
    taken = diffuser.solve(goal_request(goal_stamp_ns=9 * S), RuntimeSettings(transform_tolerance_s=1.5), states,
                           tf=tf)
    assert taken.ok, taken.error
