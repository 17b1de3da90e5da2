"""planner_node with a kuka-stacking bundle: every labelled state on ``observation`` is planned; the
plan comes back as a JointTrajectory of the 7 iiwa joints per knot, the 4 attach values per knot
on plan_attach with the same stamp and times, a Path of
the planned end effector (forward kinematics), attribution and a result, to a default-QoS client.
Bad states (NaN, wrong size, joints outside their limits) get an ERROR result and the node stays up."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Path
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import stacking_messages as sm
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import stamp_to_ns, status_values

STACKING_PLANNER_DOMAIN, STACKING_BAD_INPUT_DOMAIN = 151, 152
DEFAULT_DEPTH = 10
TIMEOUT_S = 25.0
KNOTS, STRIDE, DT = 32, 4, 10 / 240


def first_state(data_path) -> np.ndarray:
    from rgg_ros.domains import domain_for

    arrays, _ = domain_for("kuka-stacking").read_dataset(data_path)
    return arrays["observations"][0].astype(np.float64)


def test_a_state_gets_a_joint_trajectory_end_effector_path_attribution_and_result(
        planner_in_process, tiny_stacking_bundle, tiny_stacking_data, topic_inbox, publish_until, result_stamp):
    from sim_bridge.envs.kuka_kinematics import KukaKinematics
    from rgg_ros.tasks.stacking_spec import state_names

    state = first_state(tiny_stacking_data)
    with planner_in_process(STACKING_PLANNER_DOMAIN, bundle=str(tiny_stacking_bundle)) as (ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        attach = topic_inbox(client, JointTrajectory, itf.PLAN_ATTACH.name)
        paths = topic_inbox(client, Path, itf.PLAN.name)
        markers = topic_inbox(client, MarkerArray, itf.PLAN_MARKERS.name)
        attributions = topic_inbox(client, Float32MultiArray, itf.PLAN_ATTRIBUTION.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S)
        stamp = 1_700_000_000_000_000_007
        msg = lm.observation_msg(state, state_names(), stamp, step=0)
        assert publish_until(states, msg, lambda: trajectories.stamped(stamp) and paths.stamped(stamp)
                             and results.stamped(stamp, result_stamp) and markers.messages
                             and attributions.messages and attach.stamped(stamp))
        (trajectory,) = trajectories.stamped(stamp)
        (gripper,) = attach.stamped(stamp)
        (path,) = paths.stamped(stamp)
        values = status_values(results.stamped(stamp, result_stamp)[0])
        marker = markers.messages[-1].markers[0]
        attribution = attributions.messages[-1]
    # the arm's trajectory names the robot's joints only, with positions and velocities
    assert tuple(trajectory.joint_names) == tuple(f"lbr_iiwa_joint_{j}" for j in range(1, 8))
    points = trajectory.points
    assert len(points) == KNOTS and all(len(p.positions) == len(p.velocities) == 7 for p in points)
    times = [stamp_to_ns(p.time_from_start) for p in points]
    assert times == [k * round(STRIDE * DT * 1e9) for k in range(KNOTS)]
    np.testing.assert_allclose(points[0].positions, state[:7], atol=1e-5)   # knot 0: the state planned from
    planned = np.array([p.positions for p in points])
    np.testing.assert_allclose([p.velocities for p in points[1:-1]],
                               (planned[2:] - planned[:-2]) / (2 * STRIDE * DT), atol=1e-6)
    assert points[-1].velocities.tolist() == [0.0] * 7
    # the gripper's part: one attach value per block and knot, at the same times
    assert tuple(gripper.joint_names) == tuple(f"block{b}_attach" for b in range(4))
    assert [stamp_to_ns(p.time_from_start) for p in gripper.points] == times
    assert all(len(p.positions) == 4 for p in gripper.points)
    np.testing.assert_allclose(gripper.points[0].positions, state[[14, 22, 30, 38]], atol=1e-5)
    # the path is the end effector at the planned joints, a pose per knot at the knots' times
    kin = KukaKinematics()
    try:
        expected, _ = kin.end_effector_poses(planned)
    finally:
        kin.close()
    np.testing.assert_allclose(sm.path_positions(path), expected, atol=1e-6)
    assert [stamp_to_ns(p.header.stamp) - stamp for p in path.poses] == [
        k * round(STRIDE * DT * 1e9) for k in range(KNOTS)]
    assert len(marker.points) == len(marker.colors) == KNOTS
    assert len(attribution.data) == KNOTS - 1
    assert values[itf.PlanKeys.RESULT] == "NONE" and values[itf.PlanKeys.SOURCE] == "observation"


def test_nan_wrong_size_and_joints_outside_limits_are_refused_and_the_node_stays_up(
        planner_in_process, tiny_stacking_bundle, tiny_stacking_data, topic_inbox, publish_until, result_stamp):
    from rgg_ros.tasks.stacking_spec import state_names

    state = first_state(tiny_stacking_data)
    nan, outside = state.copy(), state.copy()
    nan[9] = np.nan
    outside[1] = 3.0          # joint 2's limit is 2.09 rad
    with planner_in_process(STACKING_BAD_INPUT_DOMAIN, bundle=str(tiny_stacking_bundle)) as (ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        diagnostics = topic_inbox(client, DiagnosticArray, itf.DIAGNOSTICS.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S)
        names = state_names()
        cases = ((21, lm.observation_msg(nan, names, 21)), (22, lm.observation_msg(state[:38], names[:38], 22)),
                 (23, lm.observation_msg(outside, names, 23)), (24, lm.observation_msg(state, names, 24)))
        for stamp, msg in cases:
            assert publish_until(states, msg, lambda: trajectories.stamped(stamp)
                                 and results.stamped(stamp, result_stamp))
        reasons = {}
        for stamp, _ in cases[:3]:
            (trajectory,) = trajectories.stamped(stamp)
            assert trajectory.points == []       # the simulator learns there is no plan for that state
            values = status_values(results.stamped(stamp, result_stamp)[0])
            assert values[itf.PlanKeys.RESULT] == "INVALID_INPUT"
            reasons[stamp] = values[itf.PlanKeys.REASON]
        errors = [s.message for m in diagnostics.messages for s in m.status
                  if s.name == itf.PLAN_STATUS_NAME and itf.level_name(s.level) == "ERROR"]
        assert len(trajectories.stamped(24)[0].points) == KNOTS     # still planning
    assert "NaN" in reasons[21]
    assert "names its values" in reasons[22] or "39 values" in reasons[22]
    assert "joint_2" in reasons[23] and "outside its limits" in reasons[23]
    assert len(errors) >= 3 and any("outside its limits" in e for e in errors)


def test_the_conditional_tasks_goal_order_reaches_a_planner_that_takes_it(
        planner_in_process, tiny_conditional_stacking_bundle, tiny_stacking_data, topic_inbox, publish_until, result_stamp):
    from rgg_ros.domains import domain_for
    from rgg_ros.nodes.closed_loop_outputs import closed_loop_messages
    from rgg_ros.tasks.stacking_spec import state_names

    state = first_state(tiny_stacking_data)
    takes_goal = closed_loop_messages(domain_for("kuka-stacking-conditional")).takes_goal
    with planner_in_process(STACKING_BAD_INPUT_DOMAIN + 1, bundle=str(tiny_conditional_stacking_bundle)) as (
            ros, node, client):
        trajectories = topic_inbox(client, JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name)
        results = topic_inbox(client, DiagnosticStatus, itf.PLAN_RESULT.name)
        states = client.create_publisher(Float32MultiArray, itf.OBSERVATION.name, DEFAULT_DEPTH)
        assert wait_for_subscribers(states, timeout_s=TIMEOUT_S)
        msg = lm.observation_msg(state, state_names(), 31, step=0, goal=[2, 0, 3, 1])
        assert publish_until(states, msg, lambda: trajectories.stamped(31) and results.stamped(31, result_stamp))
        values = status_values(results.stamped(31, result_stamp)[0])
        assert values[itf.PlanKeys.RESULT] == "NONE" and len(trajectories.stamped(31)[0].points) == KNOTS
    # the goal order goes to a domain that checks goals; one that takes none plans without it
    assert (values.get(itf.PlanKeys.GOAL) == "[2.0000, 0.0000, 3.0000, 1.0000]") == takes_goal
