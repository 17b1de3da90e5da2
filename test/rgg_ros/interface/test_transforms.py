"""Rigid transform math, checked against values worked out by hand."""
import math

import numpy as np
import pytest

from rgg_ros.interface.transforms import Transform, slerp, yaw_quaternion


def test_composition_applies_the_right_transform_first():
    a_b = Transform.planar(1.0, 0.0, math.pi / 2)    # b at (1, 0) in a, turned 90 deg
    b_c = Transform.planar(2.0, 0.0, 0.0)            # c at (2, 0) in b
    a_c = a_b * b_c
    np.testing.assert_allclose(a_c.apply_point((0.0, 0.0)), [1.0, 2.0], atol=1e-12)
    assert a_c.yaw == pytest.approx(math.pi / 2)


def test_the_inverse_undoes_the_transform():
    t = Transform.planar(3.0, -1.0, 0.7)
    np.testing.assert_allclose((t * t.inverse()).translation, 0.0, atol=1e-12)
    np.testing.assert_allclose(t.inverse().apply_point(t.apply_point((0.5, 0.25))), [0.5, 0.25], atol=1e-12)


def test_a_pose_and_a_velocity_in_the_parent_frame():
    t = Transform.planar(1.0, 1.0, math.pi / 2)
    x, y, yaw = t.apply_pose(1.0, 0.0, math.pi / 4)
    assert (x, y) == pytest.approx((1.0, 2.0)) and yaw == pytest.approx(3 * math.pi / 4)
    np.testing.assert_allclose(t.apply_vector((1.0, 0.0)), [0.0, 1.0], atol=1e-12)   # rotated, not moved


def test_slerp_takes_the_shorter_arc():
    a, b = yaw_quaternion(0.0), -yaw_quaternion(math.pi / 2)    # -q: the same rotation
    half = Transform(np.zeros(3), slerp(a, b, 0.5))
    assert half.yaw == pytest.approx(math.pi / 4)


@pytest.mark.parametrize("rotation, reason", [((0, 0, 0, 0), "zero quaternion"), ((0, 0, math.nan, 1), "NaN")])
def test_bad_quaternions_are_refused(rotation, reason):
    with pytest.raises(ValueError, match=reason):
        Transform.of((0, 0, 0), rotation)


def test_an_unnormalized_quaternion_is_normalized():
    t = Transform.of((0, 0, 0), (0, 0, 2 * math.sin(0.5), 2 * math.cos(0.5)))
    assert np.linalg.norm(t.rotation) == pytest.approx(1.0) and t.yaw == pytest.approx(1.0)
