"""Locomotion states and plans to ROS messages and back."""
import math

import numpy as np
import pytest
from std_msgs.msg import Float32MultiArray, MultiArrayDimension

from rgg_ros.domains.locomotion import layout_of
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface.messages import stamp_to_ns

HOPPER = layout_of("hopper")
DT = 0.008


def test_an_observation_keeps_its_names_and_stamp():
    values = np.arange(11, dtype=np.float64) / 10
    msg = lm.observation_msg(values, HOPPER.observations, 1_700_000_000_000_000_001)
    back = lm.observation_from_msg(msg)
    np.testing.assert_allclose(back.values, values, atol=1e-6)
    assert back.names == HOPPER.observations and back.stamp_ns == 1_700_000_000_000_000_001
    assert msg.layout.dim[0].size == 11 and back.step is None
    assert lm.observation_from_msg(lm.observation_msg(values, HOPPER.observations, 5, step=17)).step == 17


def test_a_plain_float32_multi_array_has_neither_names_nor_stamp():
    back = lm.observation_from_msg(Float32MultiArray(data=[1.0, 2.0]))
    assert back.names is None and back.stamp_ns is None and back.values.tolist() == [1.0, 2.0]


def test_a_malformed_stamp_label_is_refused_by_name():
    msg = Float32MultiArray(data=[1.0])
    msg.layout.dim = [MultiArrayDimension(label="stamp_ns=soon", size=1, stride=1)]
    with pytest.raises(ValueError, match="stamp"):
        lm.observation_from_msg(msg)
    with pytest.raises(ValueError, match="names"):
        lm.observation_msg([1.0, 2.0], ("a",), 0)


def test_the_joint_layout_finds_each_actuated_joints_position_and_velocity():
    joints = lm.JointLayout.of(HOPPER.observations, HOPPER.actions)
    assert joints.joints == ("thigh", "leg", "foot")
    assert joints.position_index == (2, 3, 4) and joints.velocity_index == (8, 9, 10)
    with pytest.raises(ValueError, match="knee"):
        lm.JointLayout.of(HOPPER.observations, ("knee_torque",))


def test_a_plan_becomes_a_joint_trajectory_with_positions_velocities_torques_and_times():
    rng = np.random.default_rng(0)
    states, actions = rng.normal(size=(5, 11)), rng.uniform(-1, 1, (5, 3))
    joints = lm.JointLayout.of(HOPPER.observations, HOPPER.actions)
    msg = lm.plan_joint_trajectory(states, actions, joints, DT, "map", 42)
    assert stamp_to_ns(msg.header.stamp) == 42 and msg.header.frame_id == "map"
    back = lm.joint_trajectory_arrays(msg)
    np.testing.assert_allclose(back.positions, states[:, 2:5])
    np.testing.assert_allclose(back.velocities, states[:, 8:11])
    np.testing.assert_allclose(back.efforts, actions)
    assert back.times_ns.tolist() == [0, 8_000_000, 16_000_000, 24_000_000, 32_000_000]
    assert lm.empty_joint_trajectory(joints, "map", 42).points == []
    with pytest.raises(ValueError, match="actions"):
        lm.plan_joint_trajectory(states, actions[:2], joints, DT, "map", 42)


def test_the_torso_path_integrates_the_forward_velocity_and_keeps_height_and_pitch():
    states = np.zeros((4, 11))
    states[:, 0] = [1.2, 1.25, 1.3, 1.25]            # root_z
    states[:, 1] = [0.0, 0.1, -0.2, 0.3]             # root_angle
    states[:, 5] = [1.0, 2.0, 3.0, 4.0]              # root_vx
    path = lm.torso_path(states, HOPPER.observations, DT, "map", 1000)
    xzp = lm.path_xz_pitch(path)
    np.testing.assert_allclose(xzp[:, 0], [0.0, 0.008, 0.024, 0.048])
    np.testing.assert_allclose(xzp[:, 1], states[:, 0])
    np.testing.assert_allclose(xzp[:, 2], states[:, 1], atol=1e-12)
    q = path.poses[1].pose.orientation
    assert q.x == 0.0 and q.z == 0.0 and math.isclose(q.y * q.y + q.w * q.w, 1.0)
    assert [stamp_to_ns(p.header.stamp) for p in path.poses] == [1000 + h * 8_000_000 for h in range(4)]


def test_joint_states_carry_every_joint():
    msg = lm.joint_state_msg(("root_x", "thigh"), [0.5, 0.1], [1.0, -1.0], 7)
    names, q, v, stamp = lm.joint_state_arrays(msg)
    assert names == ("root_x", "thigh") and q.tolist() == [0.5, 0.1] and v.tolist() == [1.0, -1.0] and stamp == 7


def test_the_torso_markers_follow_the_path_in_the_x_z_plane_coloured_per_knot():
    states = np.zeros((3, 11))
    states[:, 0], states[:, 5] = 1.25, 1.0
    path = lm.torso_path(states, HOPPER.observations, DT, "map", 0)
    (marker,) = lm.torso_markers(path, np.array([0.0, 1.0]), True).markers
    assert [(p.x, p.y, p.z) for p in marker.points] == [(0.0, 0.0, 1.25), (0.008, 0.0, 1.25), (0.016, 0.0, 1.25)]
    assert len(marker.colors) == 3 and marker.colors[0].b > marker.colors[2].b   # low blue, high red


def test_a_joint_state_gives_the_observation_by_joint_name_with_the_simulators_velocity_clip():
    names = ("leg", "root_x", "foot", "root_angle", "thigh", "root_z")
    q = {"root_x": 5.0, "root_z": 1.2, "root_angle": 0.1, "thigh": -0.3, "leg": -0.4, "foot": 0.2}
    v = {"root_x": 12.0, "root_z": -0.5, "root_angle": -11.0, "thigh": 0.3, "leg": 0.0, "foot": 3.0}
    msg = lm.joint_state_msg(names, [q[n] for n in names], [v[n] for n in names], 42)
    observation_names = layout_of("hopper").observations
    obs = lm.observation_from_joint_state(msg, observation_names, velocity_clip=10.0)
    assert obs.names == observation_names and obs.stamp_ns == 42
    np.testing.assert_array_equal(obs.values, [1.2, 0.1, -0.3, -0.4, 0.2, 10.0, -0.5, -10.0, 0.3, 0.0, 3.0])
    unclipped = lm.observation_from_joint_state(msg, observation_names)
    assert unclipped.values[5] == 12.0 and unclipped.values[7] == -11.0


def test_a_joint_state_without_a_needed_joint_or_with_short_arrays_is_refused_by_name():
    names = ("root_x", "root_z", "root_angle", "thigh", "leg")
    with pytest.raises(ValueError, match="no joint 'foot'"):
        lm.observation_from_joint_state(lm.joint_state_msg(names, [0.0] * 5, [0.0] * 5, 1), layout_of("hopper").observations)
    with pytest.raises(ValueError, match="carries 5 positions and 0 velocities"):
        lm.observation_from_joint_state(lm.joint_state_msg(names, [0.0] * 5, [], 1), layout_of("hopper").observations)
