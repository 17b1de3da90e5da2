"""The Maze2D bridge's frames on TF: ``map -> odom`` once on ``/tf_static``, ``odom -> base_link``
at every state on ``/tf``, as a robot's localization and odometry publish them.

``odom`` sits at a fixed pose in ``map`` (the bridge's ``odom_x``, ``odom_y``, ``odom_yaw``;
identity by default). ``base_link`` is the point mass at its position, turned as ``map`` (yaw 0):
the ball does not rotate, and a frame turned to the velocity's heading would spin at rest. So the
body's axes are the map's, and an odometry twist in ``base_link`` is the map-frame velocity.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import header
from rgg_ros.interface.optional_interfaces import missing_reason
from rgg_ros.interface.qos import qos_profile
from rgg_ros.interface.transforms import Transform


def base_in_odom(xy, map_to_odom: Transform) -> Transform:
    """``base_link`` in ``odom``: the ball at ``xy`` in map, its axes the map's."""
    return map_to_odom.inverse() * Transform.planar(float(xy[0]), float(xy[1]), 0.0)


def transform_msg(parent: str, child: str, stamp_ns: int, t: Transform):
    """A geometry_msgs/TransformStamped of ``t`` (child coordinates -> parent coordinates)."""
    from geometry_msgs.msg import TransformStamped

    msg = TransformStamped(header=header(parent, stamp_ns), child_frame_id=child)
    tr, q = msg.transform.translation, msg.transform.rotation
    tr.x, tr.y, tr.z = (float(v) for v in t.translation)
    q.x, q.y, q.z, q.w = (float(v) for v in t.rotation)
    return msg


def unavailable_reason() -> str | None:
    """Why TF cannot be published here (None: it can)."""
    return missing_reason("tf2_msgs.msg", ("TFMessage",), "/tf and /tf_static are not published")


class TfPublisher:
    """``node``'s publishers of /tf and /tf_static for the frames ``map_frame`` -> ``odom_frame``
    -> ``base_frame``."""

    def __init__(self, node, map_frame: str, odom_frame: str, base_frame: str, map_to_odom: Transform):
        from tf2_msgs.msg import TFMessage

        self._message = TFMessage
        self.map_frame, self.odom_frame, self.base_frame = map_frame, odom_frame, base_frame
        self.map_to_odom = map_to_odom
        self._tf = node.create_publisher(TFMessage, itf.TF.name, qos_profile(itf.TF))
        self._static = node.create_publisher(TFMessage, itf.TF_STATIC.name, qos_profile(itf.TF_STATIC))

    @property
    def publishers(self) -> tuple:
        return self._tf, self._static

    def publish_static(self, stamp_ns: int) -> None:
        """``map -> odom``, latched: a listener that starts later still gets it."""
        self._static.publish(self._message(transforms=[
            transform_msg(self.map_frame, self.odom_frame, stamp_ns, self.map_to_odom)]))

    def publish_state(self, state: np.ndarray, stamp_ns: int) -> None:
        """``odom -> base_link`` of the state (x, y, ...) in map, at ``stamp_ns``."""
        self._tf.publish(self._message(transforms=[
            transform_msg(self.odom_frame, self.base_frame, stamp_ns, base_in_odom(state[:2], self.map_to_odom))]))
