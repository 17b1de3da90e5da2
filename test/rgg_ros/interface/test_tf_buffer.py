"""The TF buffer against transforms worked out by hand."""
import math

import numpy as np
import pytest

from rgg_ros.interface.tf_buffer import ExtrapolationError, StampedTransform, TransformBuffer, TransformError
from rgg_ros.interface.transforms import Transform

S = 1_000_000_000


def link(parent, child, stamp_s, x, y, yaw):
    return StampedTransform(parent, child, round(stamp_s * S), Transform.planar(x, y, yaw))


def robot_tree() -> TransformBuffer:
    """map -> odom (static: 1 m along x, turned 90 deg), odom -> base_link at t = 1 s and 2 s."""
    buffer = TransformBuffer()
    buffer.add(link("map", "odom", 0, 1.0, 0.0, math.pi / 2), static=True)
    buffer.add(link("odom", "base_link", 1, 2.0, 0.0, 0.0))
    buffer.add(link("odom", "base_link", 2, 4.0, 0.0, math.pi / 2))
    return buffer


def test_a_chain_composes_down_the_tree():
    # base_link at (2, 0) in odom; odom's x axis is map's y: base_link at (1, 2) in map, yaw 90 deg
    found = robot_tree().lookup("map", "base_link", 1 * S)
    np.testing.assert_allclose(found.transform.apply_point((0.0, 0.0)), [1.0, 2.0], atol=1e-12)
    assert found.transform.yaw == pytest.approx(math.pi / 2)
    assert found.stamp_ns == 1 * S


def test_the_reverse_lookup_is_the_inverse():
    buffer = robot_tree()
    forward = buffer.lookup("map", "base_link", 1 * S).transform
    backward = buffer.lookup("base_link", "map", 1 * S).transform
    np.testing.assert_allclose(backward.apply_point((1.0, 2.0)), [0.0, 0.0], atol=1e-12)   # base_link's origin
    # map's origin is (-1, -2) from base_link in map's axes; in base_link's (turned 90 deg): (-2, 1)
    np.testing.assert_allclose(backward.apply_point((0.0, 0.0)), [-2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose((forward * backward).translation, 0.0, atol=1e-12)


def test_siblings_connect_through_their_common_parent():
    buffer = TransformBuffer()
    buffer.add(link("map", "a", 0, 1.0, 0.0, 0.0), static=True)
    buffer.add(link("map", "b", 0, 0.0, 1.0, math.pi), static=True)
    # a's origin (1, 0) in map; in b (at (0, 1), turned 180 deg): (-1, 1)
    found = buffer.lookup("b", "a")
    np.testing.assert_allclose(found.transform.apply_point((0.0, 0.0)), [-1.0, 1.0], atol=1e-12)
    assert found.stamp_ns == 0    # all static


def test_interpolation_is_linear_in_translation_and_slerp_in_rotation():
    found = robot_tree().lookup("odom", "base_link", round(1.25 * S))
    np.testing.assert_allclose(found.transform.translation, [2.5, 0.0, 0.0], atol=1e-12)
    assert found.transform.yaw == pytest.approx(math.pi / 8)    # a quarter of the 90 deg turn


def test_stamp_zero_is_the_newest_common_time():
    buffer = robot_tree()
    buffer.add(link("base_link", "laser", 1.5, 0.1, 0.0, 0.0))
    found = buffer.lookup("map", "laser")
    assert found.stamp_ns == round(1.5 * S)    # the laser's newest, older than base_link's


def test_extrapolation_beyond_the_tolerance_is_refused_naming_frames_and_times():
    buffer = robot_tree()
    with pytest.raises(ExtrapolationError) as e:
        buffer.lookup("map", "base_link", round(2.5 * S), tolerance_ns=round(0.1 * S))
    text = str(e.value)
    assert "future" in text and "2.500000" in text and "2.000000" in text
    assert "[base_link]" in text and "[map]" in text
    with pytest.raises(ExtrapolationError, match="past"):
        buffer.lookup("map", "base_link", round(0.5 * S))
    within = buffer.lookup("map", "base_link", round(2.05 * S), tolerance_ns=round(0.1 * S))
    np.testing.assert_allclose(within.transform.apply_point((0.0, 0.0)), [1.0, 4.0], atol=1e-12)


def test_a_missing_frame_is_named():
    with pytest.raises(TransformError, match="source frame 'base_footprint' does not exist"):
        robot_tree().lookup("map", "base_footprint")


def test_two_trees_do_not_connect():
    buffer = robot_tree()
    buffer.add(link("world", "camera", 0, 0.0, 0.0, 0.0), static=True)
    with pytest.raises(TransformError, match="not part of the same tree"):
        buffer.lookup("map", "camera")


def test_old_transforms_leave_the_cache_and_a_new_parent_replaces_the_link():
    buffer = TransformBuffer(cache_time_s=1.0)
    for t in range(5):
        buffer.add(link("odom", "base_link", t, float(t), 0.0, 0.0))
    with pytest.raises(ExtrapolationError, match="past"):
        buffer.lookup("odom", "base_link", 2 * S)          # older than 1 s before the newest (4 s)
    assert buffer.lookup("odom", "base_link", 3 * S).transform.translation[0] == pytest.approx(3.0)
    buffer.add(link("map", "base_link", 5, 7.0, 0.0, 0.0))
    assert buffer.lookup("map", "base_link").transform.translation[0] == pytest.approx(7.0)


@pytest.mark.parametrize("bad, reason", [
    (StampedTransform("", "a", 0, Transform.identity()), "non-empty"),
    (StampedTransform("a", "/a", 0, Transform.identity()), "its own parent"),
    (StampedTransform("a", "b", -1, Transform.identity()), "negative stamp"),
])
def test_bad_transforms_are_refused(bad, reason):
    with pytest.raises(ValueError, match=reason):
        TransformBuffer().add(bad)


def test_a_leading_slash_names_the_same_frame():
    buffer = robot_tree()
    assert buffer.lookup("/map", "base_link", S).stamp_ns == S


def test_waiting_for_a_transform_as_new_as_a_goal():
    import threading

    buffer = robot_tree()
    later = threading.Timer(0.05, lambda: buffer.add(link("odom", "base_link", 3, 6.0, 0.0, 0.0)))
    later.start()
    found = buffer.wait_latest("odom", "base_link", 3 * S, timeout_s=5.0)
    assert found.stamp_ns == 3 * S and found.transform.translation[0] == pytest.approx(6.0)
    stale = buffer.wait_latest("odom", "base_link", 9 * S, timeout_s=0.01)   # none that new: the newest
    assert stale.stamp_ns == 3 * S
    with pytest.raises(TransformError, match="does not exist"):
        TransformBuffer().wait_latest("map", "base_link", 0, timeout_s=0.01)


def test_stamps_lists_the_times_a_link_holds():
    buffer = robot_tree()
    assert buffer.stamps("base_link") == [1 * S, 2 * S]
    assert buffer.stamps("odom") == [0]          # static
    assert buffer.stamps("map") == []            # the root has no link to a parent
