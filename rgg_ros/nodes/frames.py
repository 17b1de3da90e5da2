"""Starts and goals into the planner's frame through TF, and the robot's pose from TF (no ROS here).

A pose in the planner's frame (``RuntimeSettings.frame_id``, the node's ``global_frame``) is taken
as it is; a goal with an empty frame is too (``ros2 topic pub``'s default). Any other frame is
transformed through the TF buffer at the message's stamp (0: the newest), within
``transform_tolerance``: the position moved and turned, a velocity only turned. A frame TF cannot
connect is TF_ERROR, naming the missing transform. Without a buffer (tf2_msgs not importable)
every other frame is TF_ERROR, as before TF was read.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.interface.topics import clip
from rgg_ros.planner import PlanningInputError
from rgg_ros.interface.tf_buffer import NS_PER_S, LookedUp, TransformBuffer, TransformError


def in_planning_frame(what: str, values: np.ndarray, frame: str, stamp_ns: int, global_frame: str,
                      tolerance_s: float, tf: TransformBuffer | None) -> np.ndarray:
    """``values`` ((x, y) or (x, y, vx, vy), in ``frame`` at ``stamp_ns``) in ``global_frame``."""
    if frame == global_frame or (what == "goal" and frame == ""):
        return values
    where = f"{what} is in frame {clip(repr(frame))}, the planner plans in {global_frame!r}"
    if tf is None:
        raise PlanningInputError(f"{where} (no TF is read: tf2_msgs is not importable)", "TF_ERROR")
    try:
        found = tf.lookup(global_frame, frame, stamp_ns, round(tolerance_s * NS_PER_S))
    except TransformError as e:
        raise PlanningInputError(f"{where}: no transform {global_frame} <- {clip(frame)}: {e}", "TF_ERROR") from None
    return transformed(values, found)


def transformed(values: np.ndarray, found: LookedUp) -> np.ndarray:
    """A position (and velocity) of the looked-up source frame in its target frame."""
    values = np.asarray(values, dtype=np.float64)
    if values.size < 2 or not np.isfinite(values[:4]).all():
        return values      # the planner's own checks name what is wrong with it
    out = values.copy()
    out[:2] = found.transform.apply_point(values[:2])
    if values.size >= 4:
        out[2:4] = found.transform.apply_vector(values[2:4])
    return out


def pose_from_tf(tf: TransformBuffer | None, global_frame: str, base_frame: str, min_stamp_ns: int,
                 timeout_s: float) -> tuple[np.ndarray, int]:
    """The robot's position ``global_frame`` <- ``base_frame`` from TF, waited for (at most
    ``timeout_s``) until it is at least as new as ``min_stamp_ns``, and its stamp (0: static)."""
    if tf is None:
        raise PlanningInputError("no start state: nothing received on 'odom' or 'observation' yet", "NO_START")
    try:
        found = tf.wait_latest(global_frame, base_frame, min_stamp_ns, timeout_s)
    except TransformError as e:
        raise PlanningInputError(f"no start state: no transform {global_frame} -> {clip(base_frame)} on /tf "
                                 f"(global_frame -> robot_base_frame) and nothing received on 'odom': {e}",
                                 "TF_ERROR") from None
    return found.transform.apply_point((0.0, 0.0)), found.stamp_ns
