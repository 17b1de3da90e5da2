"""Every subscription of ours matches the publishers ROS users have, and our own publishers."""
import pytest

from rgg_ros.interface import topics as itf

TOPICS = [v for v in vars(itf).values() if isinstance(v, itf.Topic)]
DEFAULT_PUBLISHER = itf.QosSpec(10)                      # create_publisher(type, topic, 10)
SENSOR_DATA_PUBLISHER = itf.QosSpec(5, reliable=False)   # rclpy's qos_profile_sensor_data


def compatible(writer: itf.QosSpec, reader: itf.QosSpec) -> bool:
    """DDS request/offered: the writer must offer at least what the reader requests."""
    return (writer.reliable or not reader.reliable) and (writer.transient_local or not reader.transient_local)


@pytest.mark.parametrize("topic", [itf.ODOM, itf.GOAL_POSE, itf.OBSERVATION, itf.PLAN, itf.PLAN_TRAJECTORY],
                         ids=lambda t: t.name)
def test_inputs_accept_default_qos_publishers(topic):
    assert compatible(DEFAULT_PUBLISHER, topic.reader_qos)


@pytest.mark.parametrize("topic", [itf.ODOM, itf.OBSERVATION], ids=lambda t: t.name)
def test_states_accept_sensor_data_publishers(topic):
    assert compatible(SENSOR_DATA_PUBLISHER, topic.reader_qos)


@pytest.mark.parametrize("topic", TOPICS, ids=lambda t: t.name)
def test_our_publishers_match_our_readers_and_volatile_ones(topic):
    assert compatible(topic.qos, topic.reader_qos)
    assert compatible(topic.qos, itf.QosSpec(10))      # RViz's default subscription
