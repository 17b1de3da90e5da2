"""Every plan the simulator receives is checked before the follower takes it (no ROS graph)."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from rgg_ros.interface.messages import plan_to_path, plan_to_trajectory
from rgg_ros.planner import Plan
from sim_bridge.nodes import conversions as cv
from sim_bridge.plan_follower import MAX_PLAN_EPISODES, InvalidPlan, PlanLimits

EPISODE_STEPS, DT = 300, 0.01
LIMITS = PlanLimits.for_episode("map", EPISODE_STEPS, DT)


def plan_of(n=5):
    w = np.zeros((n, 4))
    w[:, 0] = np.linspace(0.0, 1.0, n)
    return Plan(states=w[[0, -1]], waypoints=w, actions=np.zeros((n, 2)), stride=1)


def trajectory(n=5, frame="map"):
    return plan_to_trajectory(plan_of(n), frame, 10**9, "base")


def test_limits_follow_the_episode_length():
    assert LIMITS.max_points == MAX_PLAN_EPISODES * EPISODE_STEPS + 1
    assert LIMITS.max_span_ns == round(MAX_PLAN_EPISODES * EPISODE_STEPS * DT * 1e9)


def test_good_plans_pass_and_an_empty_one_is_still_the_hold_signal():
    assert len(cv.timed_trajectory(trajectory(), LIMITS).xy) == 5
    assert len(cv.timed_plan(plan_to_path(plan_of(), "map", 10**9), LIMITS).xy) == 5
    assert cv.timed_trajectory(MultiDOFJointTrajectory(header=trajectory().header), LIMITS).empty


def _bare_points():
    msg = trajectory()
    msg.points = [MultiDOFJointTrajectoryPoint() for _ in range(3)]
    return msg


def _no_velocities():
    msg = trajectory()
    msg.points[1].velocities = []
    return msg


def _huge():
    msg = trajectory(2)
    point = msg.points[0]
    msg.points = [point] * (LIMITS.max_points + 1)
    return msg


def _nan_position():
    msg = trajectory()
    msg.points[2].transforms[0].translation.y = math.nan
    return msg


def _inf_velocity():
    msg = trajectory()
    msg.points[2].velocities[0].linear.x = math.inf
    return msg


def _backwards():
    msg = trajectory()
    msg.points[3].time_from_start.sec = 0
    msg.points[3].time_from_start.nanosec = 0
    return msg


def _years_long():
    msg = trajectory(2)
    msg.points[1].time_from_start.sec = 2**31 - 1
    return msg


@pytest.mark.parametrize("make, problem", [
    (_bare_points, "point 0 carries no transform"),
    (_no_velocities, "point 1 carries no transform or no velocity"),
    (_huge, f"{LIMITS.max_points + 1} points, more than {LIMITS.max_points}"),
    (_nan_position, "position is NaN or inf"),
    (_inf_velocity, "velocity is NaN or inf"),
    (_backwards, "increase strictly"),
    (_years_long, "points span"),
    (lambda: trajectory(frame="x" * 10_000), "plan in frame 'xxx"),
])
def test_a_bad_trajectory_is_refused_naming_the_problem(make, problem):
    with pytest.raises(InvalidPlan, match=problem) as e:
        cv.timed_trajectory(make(), LIMITS)
    assert len(str(e.value)) < 1000   # a received frame id is clipped


def test_a_bad_path_is_refused_naming_the_problem():
    path = plan_to_path(plan_of(), "map", 10**9)
    path.poses[1].pose.position.x = math.nan
    with pytest.raises(InvalidPlan, match="NaN"):
        cv.timed_plan(path, LIMITS)
    path = plan_to_path(plan_of(), "map", 10**9)
    path.poses[2].header.frame_id = "odom"
    with pytest.raises(InvalidPlan, match="a pose is in frame 'odom'"):
        cv.timed_plan(path, LIMITS)
    path = plan_to_path(plan_of(), "map", 10**9)
    path.poses = [PoseStamped(header=path.poses[0].header)] * 2   # two poses at one stamp
    with pytest.raises(InvalidPlan, match="increase strictly"):
        cv.timed_plan(path, LIMITS)
    with pytest.raises(InvalidPlan, match="plan in frame"):
        cv.timed_plan(Path(), LIMITS)   # no frame at all
