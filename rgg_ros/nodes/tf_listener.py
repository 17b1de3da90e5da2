"""A node's TF listener: ``/tf`` and ``/tf_static`` into a ``TransformBuffer``, as tf2's
TransformListener subscribes them (``/tf`` reliable, volatile, depth 100; ``/tf_static`` reliable,
transient_local). tf2_msgs is optional: where it cannot be imported the node reads no TF and says
so once (``unavailable_reason``). A transform the buffer refuses (empty or equal frames, NaN, a
zero quaternion) is dropped with a warning naming it; the others of its message are kept.
"""
from __future__ import annotations

from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import stamp_to_ns
from rgg_ros.interface.optional_interfaces import missing_reason
from rgg_ros.interface.qos import reader_profile
from rgg_ros.interface.tf_buffer import StampedTransform, TransformBuffer
from rgg_ros.interface.transforms import Transform


def unavailable_reason() -> str | None:
    """Why TF cannot be read here (None: it can)."""
    return missing_reason("tf2_msgs.msg", ("TFMessage",), "/tf and /tf_static are not read, so starts and "
                          "goals must be in the planner's frame")


def stamped_transform(msg) -> StampedTransform:
    """A geometry_msgs/TransformStamped as plain fields (ValueError for NaN or a zero quaternion)."""
    t, q = msg.transform.translation, msg.transform.rotation
    return StampedTransform(msg.header.frame_id, msg.child_frame_id, stamp_to_ns(msg.header.stamp),
                            Transform.of((t.x, t.y, t.z), (q.x, q.y, q.z, q.w)))


class TfListener:
    """Subscriptions of ``node`` to /tf and /tf_static that fill ``buffer`` (callbacks in ``group``)."""

    def __init__(self, node, buffer: TransformBuffer, callback_group=None):
        from tf2_msgs.msg import TFMessage

        self.buffer = buffer
        self._node = node
        self._subscriptions = [
            node.create_subscription(TFMessage, itf.TF.name, lambda m: self._add(m, static=False),
                                     reader_profile(itf.TF), callback_group=callback_group),
            node.create_subscription(TFMessage, itf.TF_STATIC.name, lambda m: self._add(m, static=True),
                                     reader_profile(itf.TF_STATIC), callback_group=callback_group),
        ]

    def _add(self, msg, static: bool) -> None:
        for transform in msg.transforms:
            try:
                self.buffer.add(stamped_transform(transform), static=static)
            except ValueError as e:
                self._node.get_logger().warning(f"{itf.TF_STATIC.name if static else itf.TF.name}: transform "
                                                f"dropped: {itf.clip(str(e))}", throttle_duration_sec=5.0)

    def destroy(self) -> None:
        for subscription in self._subscriptions:
            self._node.destroy_subscription(subscription)
        self._subscriptions = []
