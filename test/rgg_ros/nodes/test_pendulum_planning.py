"""planner_node serving the inverted pendulum over DDS: a cart-and-pole state on ``observation``
gets a JointTrajectory driving the cart, the planned cart as a Path and its result, stamped with
that state (the family added by docs/new-task.md, on a few-step model trained from its Minari data)."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.domains.pendulum import LAYOUT
from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import stamp_to_ns, status_values

PENDULUM_PLANNER_DOMAIN = 220
TIMEOUT_S = 25.0
DT_NS = 40_000_000          # InvertedPendulum-v5's control step, 0.04 s
LEANING = np.array([0.1, 0.05, 0.0, -0.2])   # cart 10 cm right, pole leaning 0.05 rad


def test_a_pendulum_state_gets_a_cart_trajectory_path_and_result_with_its_stamp(
        planner_in_process, pendulum_trained, in_pendulum_work, topic_inbox, publish_until, result_stamp):
    _, _, bundle = pendulum_trained
    with planner_in_process(PENDULUM_PLANNER_DOMAIN, bundle=str(bundle)) as (ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        paths = topic_inbox(client, Path, itf.PLAN.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, 10)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S), "the planner's observation reader did not match"
        stamp = 1_700_000_000_000_000_007
        msg = lm.observation_msg(LEANING, LAYOUT.observations, stamp)
        assert publish_until(states, msg, lambda: trajectories.stamped(stamp) and paths.stamped(stamp)
                             and results.stamped(stamp, result_stamp))

        (trajectory,) = trajectories.stamped(stamp)
        assert tuple(trajectory.joint_names) == ("slider",)         # the joint the force drives
        points = trajectory.points
        assert len(points) == 8 and all(len(p.positions) == len(p.velocities) == len(p.effort) == 1 for p in points)
        assert [stamp_to_ns(p.time_from_start) for p in points] == [h * DT_NS for h in range(8)]
        np.testing.assert_allclose(points[0].positions, [0.1], atol=1e-5)    # knot 0 is the state (inpainted)
        assert all(np.isfinite(p.effort[0]) for p in points)
        (path,) = paths.stamped(stamp)
        assert len(path.poses) == 8 and abs(path.poses[0].pose.position.x - 0.1) < 1e-5
        assert abs(2 * np.arctan2(path.poses[0].pose.orientation.y, path.poses[0].pose.orientation.w) - 0.05) < 1e-5
        values = status_values(results.stamped(stamp, result_stamp)[0])
        assert values[itf.PlanKeys.RESULT] == "NONE" and values[itf.PlanKeys.N_SAMPLES] == "1"


def test_a_state_off_the_rail_is_refused_with_an_empty_trajectory_that_names_it(
        planner_in_process, pendulum_trained, in_pendulum_work, topic_inbox, publish_until, result_stamp):
    _, _, bundle = pendulum_trained
    with planner_in_process(PENDULUM_PLANNER_DOMAIN + 1, bundle=str(bundle)) as (ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, 10)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S)
        msg = lm.observation_msg([2.0, 0.0, 0.0, 0.0], LAYOUT.observations, 21)
        assert publish_until(states, msg, lambda: trajectories.stamped(21) and results.stamped(21, result_stamp))
        assert trajectories.stamped(21)[0].points == []
        values = status_values(results.stamped(21, result_stamp)[0])
        assert values[itf.PlanKeys.RESULT] == "INVALID_INPUT" and "slider = 2.000" in values[itf.PlanKeys.REASON]
