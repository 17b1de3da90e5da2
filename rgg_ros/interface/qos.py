"""rclpy QoS profiles from the plain QosSpecs of ``rgg_ros.interface.topics``."""
from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rgg_ros.interface.topics import QosSpec, Topic


def qos_profile(spec: QosSpec | Topic) -> QoSProfile:
    """What a publisher of the topic offers (a Topic's ``qos``), or the QosSpec given."""
    spec = spec.qos if isinstance(spec, Topic) else spec
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE,
    )


def reader_profile(topic: Topic) -> QoSProfile:
    """What our subscriptions of the topic ask for (``Topic.reader_qos``)."""
    return qos_profile(topic.reader_qos)
