import numpy as np
from nav_msgs.msg import Path
from geometry_msgs.msg import PoseStamped

from rgg_ros.interface.messages import odometry_msg, odometry_state, stamp_to_ns
from sim_bridge.nodes import conversions as cv
from sim_bridge.plan_follower import EpisodeResult


def test_odometry_round_trip_in_the_map_frame():
    msg = odometry_msg(np.array([1.0, -2.0, 0.3, 0.4]), 123, "map", "base_link")
    assert msg.header.frame_id == "map" and msg.child_frame_id == "base_link" and stamp_to_ns(msg.header.stamp) == 123
    assert msg.pose.pose.orientation.w == 1.0
    np.testing.assert_allclose(odometry_state(msg), [1.0, -2.0, 0.3, 0.4])


def test_a_path_becomes_a_timed_plan_named_by_its_start_stamp():
    path = Path()
    path.header.stamp.sec = 2
    for i in range(3):
        pose = PoseStamped()
        pose.header.stamp.sec, pose.header.stamp.nanosec = 2, i * 10_000_000
        pose.pose.position.x = float(i)
        path.poses.append(pose)
    plan = cv.timed_plan(path)
    assert plan.start_stamp_ns == 2_000_000_000 and not plan.empty
    np.testing.assert_array_equal(plan.times_ns - plan.times_ns[0], [0, 10_000_000, 20_000_000])
    np.testing.assert_allclose(plan.xy[:, 0], [0, 1, 2])
    assert cv.timed_plan(Path()).empty


def test_a_trajectory_becomes_a_timed_plan_with_its_velocities():
    from rgg_ros.interface.messages import plan_to_trajectory
    from rgg_ros.planner import Plan

    waypoints = np.array([[0.0, 0.0, 1.0, 0.0], [0.01, 0.0, 1.0, 0.5], [0.02, 0.0, 0.0, 0.0]])
    plan = Plan(states=waypoints[[0, 2]], waypoints=waypoints, actions=np.zeros((2, 2)), stride=2)
    timed = cv.timed_trajectory(plan_to_trajectory(plan, "map", 77, "base"))
    assert timed.start_stamp_ns == 77 and timed.times_ns[0] == 77
    np.testing.assert_allclose(timed.xy, waypoints[:, :2])
    np.testing.assert_allclose(timed.velocities, waypoints[:, 2:])


def test_episode_results_go_out_as_json_and_diagnostics():
    result = EpisodeResult(2, 2, "maze2d-umaze", [0, 0, 0, 0], [1, 1], episode_return=10.0, normalized_score=5.0,
                           success=True)
    assert cv.episode_from_msg(cv.episode_msg(result)) == result.to_dict()
    (status,) = cv.episode_diagnostics(result, 0).status
    assert status.level == status.OK and "score 5.0" in status.message
    failed = EpisodeResult(3, 3, "maze2d-umaze", [0, 0, 0, 0], [1, 1])
    assert cv.episode_diagnostics(failed, 0).status[0].level == status.WARN
