"""planner_node with a locomotion (goal-less) bundle: every state on ``observation`` is planned,
and the plan comes back stamped with that state, to a client using default QoS."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import stamp_to_ns, status_values
from rgg_ros.domains.locomotion import layout_of

CLOSED_LOOP_PLANNER_DOMAIN = 160
DEFAULT_DEPTH = 10     # what `create_publisher(type, topic, 10)` asks for
TIMEOUT_S = 25.0
HOPPER = layout_of("hopper")
HOPPER_DT = 0.008
# A Hopper standing still at its reset height
STANDING = np.array([1.25, 0.0, 0.0, 0.0, 0.0] + [0.0] * 6)


def test_a_default_qos_state_gets_a_joint_trajectory_torso_path_and_result_with_its_stamp(
        planner_in_process, tiny_hopper_bundle, in_hopper_data_dir, topic_inbox, publish_until, result_stamp):
    with planner_in_process(CLOSED_LOOP_PLANNER_DOMAIN, bundle=str(tiny_hopper_bundle)) as (ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        paths = topic_inbox(client, Path, itf.PLAN.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S), "the planner's observation reader did not match"
        stamp = 1_700_000_000_123_456_789
        msg = lm.observation_msg(STANDING, HOPPER.observations, stamp)
        assert publish_until(states, msg, lambda: trajectories.stamped(stamp) and paths.stamped(stamp)
                             and results.stamped(stamp, result_stamp))

        (trajectory,) = trajectories.stamped(stamp)   # planned once, however often the state came
        assert tuple(trajectory.joint_names) == ("thigh", "leg", "foot")
        points = trajectory.points
        assert len(points) == 8 and all(len(p.positions) == len(p.velocities) == len(p.effort) == 3 for p in points)
        assert [stamp_to_ns(p.time_from_start) for p in points] == [round(h * HOPPER_DT * 1e9) for h in range(8)]
        # Knot 0 is the state planned from (inpainted): its joint angles and velocities
        np.testing.assert_allclose(points[0].positions, STANDING[2:5], atol=1e-5)
        np.testing.assert_allclose(points[0].velocities, STANDING[8:11], atol=1e-5)
        (path,) = paths.stamped(stamp)
        torso = lm.path_xz_pitch(path)
        assert torso.shape == (8, 3) and torso[0, 0] == 0.0 and abs(torso[0, 1] - 1.25) < 1e-5
        (result,) = results.stamped(stamp, result_stamp)
        values = status_values(result)
        assert values[itf.PlanKeys.RESULT] == "NONE" and values[itf.PlanKeys.SOURCE] == "observation"
        assert int(values[itf.PlanKeys.GOAL_STAMP]) == stamp and itf.PlanKeys.GOAL not in values
        assert values[itf.PlanKeys.N_SAMPLES] == "8"      # the locomotion domain's default planner


def test_a_state_with_other_names_or_nan_is_refused_with_an_empty_trajectory_and_the_node_stays_up(
        planner_in_process, tiny_hopper_bundle, in_hopper_data_dir, topic_inbox, publish_until, result_stamp):
    with planner_in_process(CLOSED_LOOP_PLANNER_DOMAIN + 1, bundle=str(tiny_hopper_bundle)) as (ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S)
        renamed = ("x",) + HOPPER.observations[1:]
        nan = STANDING.copy()
        nan[3] = np.nan
        for stamp, msg in ((11, lm.observation_msg(STANDING, renamed, 11)),
                           (12, lm.observation_msg(nan, HOPPER.observations, 12)),
                           (13, lm.observation_msg(STANDING, HOPPER.observations, 13))):
            assert publish_until(states, msg, lambda: trajectories.stamped(stamp) and results.stamped(stamp, result_stamp))
        for stamp, reason in ((11, "expects root_z"), (12, "NaN")):
            (trajectory,) = trajectories.stamped(stamp)
            assert trajectory.points == []
            values = status_values(results.stamped(stamp, result_stamp)[0])
            assert values[itf.PlanKeys.RESULT] == "INVALID_INPUT" and reason in values[itf.PlanKeys.REASON]
        assert len(trajectories.stamped(13)[0].points) == 8    # still planning


def test_a_robot_drivers_joint_states_are_planned_by_joint_name_with_the_observation_topic_ignored(
        planner_in_process, tiny_hopper_bundle, in_hopper_data_dir, topic_inbox, publish_until, result_stamp):
    with planner_in_process(CLOSED_LOOP_PLANNER_DOMAIN + 2, bundle=str(tiny_hopper_bundle),
                            state_input="joint_states") as (ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        drivers = client.create_publisher(JointState, itf.JOINT_STATES.name, DEFAULT_DEPTH)
        observations = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(drivers, timeout_s=TIMEOUT_S), "the planner's joint_states reader did not match"
        # A driver's order, with a joint the state does not use
        names = ("foot", "thigh", "root_angle", "camera_pan", "leg", "root_x", "root_z")
        positions = {"root_x": 3.0, "root_z": 1.2, "root_angle": 0.05, "thigh": -0.1, "leg": -0.2, "foot": 0.3,
                     "camera_pan": 9.0}
        velocities = {"root_x": 0.5, "root_z": -0.1, "root_angle": 0.2, "thigh": 1.0, "leg": -2.0, "foot": 0.5,
                      "camera_pan": 0.0}
        stamp = 1_700_000_000_000_000_008
        msg = lm.joint_state_msg(names, [positions[n] for n in names], [velocities[n] for n in names], stamp)
        assert publish_until(drivers, msg, lambda: trajectories.stamped(stamp) and results.stamped(stamp, result_stamp))
        (trajectory,) = trajectories.stamped(stamp)
        np.testing.assert_allclose(trajectory.points[0].positions, [-0.1, -0.2, 0.3], atol=1e-5)   # thigh, leg, foot
        np.testing.assert_allclose(trajectory.points[0].velocities, [1.0, -2.0, 0.5], atol=1e-5)
        values = status_values(results.stamped(stamp, result_stamp)[0])
        assert values[itf.PlanKeys.RESULT] == "NONE" and values[itf.PlanKeys.SOURCE] == "joint_states"

        observations.publish(lm.observation_msg(STANDING, HOPPER.observations, 99))   # not read in this mode
        missing = lm.joint_state_msg(names[:-1], [0.0] * 6, [0.0] * 6, 100)            # no root_z
        assert publish_until(drivers, missing, lambda: results.stamped(100, result_stamp))
        values = status_values(results.stamped(100, result_stamp)[0])
        assert values[itf.PlanKeys.RESULT] == "INVALID_INPUT" and "no joint 'root_z'" in values[itf.PlanKeys.REASON]
        assert trajectories.stamped(99) == [] and results.stamped(99, result_stamp) == []


def test_parameters_nobody_gave_take_the_domains_defaults_and_given_ones_are_kept():
    from rgg_ros.domains.locomotion import LocomotionDomain
    from rgg_ros.nodes.planner_parameters import PARAMETERS, planner_config

    values = {p.name: p.default for p in PARAMETERS}
    hopper = LocomotionDomain("hopper-medium").planner_defaults()
    assert planner_config(values, hopper, given={"bundle"}) == hopper
    values["method"] = "gap-rank"          # the declared default, given on purpose
    chosen = planner_config(values, hopper, given={"bundle", "method"})
    assert chosen.method == "gap-rank" and chosen.sampler == hopper.sampler and chosen.guidance == hopper.guidance
    assert planner_config(values) == planner_config(values, given=None)   # Maze2D: every parameter as declared


def test_a_state_older_than_max_state_age_is_refused_on_observation(
        planner_in_process, tiny_hopper_bundle, in_hopper_data_dir, topic_inbox, publish_until, result_stamp):
    import time

    with planner_in_process(CLOSED_LOOP_PLANNER_DOMAIN + 2, bundle=str(tiny_hopper_bundle),
                            max_state_age_s=1.0) as (ros, node, client):
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S)
        old, fresh = time.time_ns() - 60_000_000_000, time.time_ns()   # a driver's stamps: 60 s ago, now
        for stamp in (old, fresh):
            msg = lm.observation_msg(STANDING, HOPPER.observations, stamp)
            assert publish_until(states, msg, lambda: results.stamped(stamp, result_stamp))
        stale = status_values(results.stamped(old, result_stamp)[0])
        assert stale[itf.PlanKeys.RESULT] == "STALE_START" and "max_state_age_s 1" in stale[itf.PlanKeys.REASON]
        assert status_values(results.stamped(fresh, result_stamp)[0])[itf.PlanKeys.RESULT] == "NONE"
