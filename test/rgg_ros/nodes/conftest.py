"""Fixtures of the ROS node tests: an in-process planner node, inboxes of interface topics."""
from contextlib import contextmanager

import pytest


@pytest.fixture
def planner_in_process():
    """``with planner_in_process(domain_id, bundle=..., ...) as (ros, node, client):`` a PlannerNode
    walked to active on its own domain, spun on a background executor with a client node beside it."""
    from rclpy.parameter import Parameter

    from rgg_ros.nodes.planner_node import PlannerNode
    from rgg_ros.harness.ros_context import spinning_context

    @contextmanager
    def run(domain_id: int, **params):
        with spinning_context(domain_id) as ros:
            node = PlannerNode(context=ros.context,
                               parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
            try:
                assert node.autostart(), "planner node did not reach active"
                ros.add(node)
                client = ros.add(ros_node("test_client", ros.context))
                yield ros, node, client
            finally:
                node.release()

    return run


def ros_node(name, context):
    import rclpy

    return rclpy.create_node(name, context=context)


@pytest.fixture
def inbox(topic_inbox):
    """``inbox(node, topic)`` for one of our interface topics (its type and QoS)."""
    from rgg_ros.harness.bag_recorder import message_class
    from rgg_ros.interface.qos import qos_profile

    return lambda node, topic: topic_inbox(node, message_class(topic.msgtype), topic.name, qos_profile(topic))


def plan_statuses(diagnostics_msgs):
    """The planner's per-plan statuses, in order, from a list of DiagnosticArray messages."""
    from rgg_ros.interface.topics import PLAN_STATUS_NAME

    return [s for m in diagnostics_msgs for s in m.status if s.name == PLAN_STATUS_NAME]


@pytest.fixture
def statuses_of():
    return plan_statuses


# ---------------------------------------------------------------------- a robot's states to the planner
REPUBLISH_S = 0.2
PUBLISH_TIMEOUT_S = 25.0


def _publish_until(pub, msg, done, timeout_s=PUBLISH_TIMEOUT_S) -> bool:
    """Publish as a robot does, again and again, until ``done()`` (a best-effort reader may lose one)."""
    import threading

    for _ in range(int(timeout_s / REPUBLISH_S)):
        pub.publish(msg)
        if threading.Event().wait(REPUBLISH_S) or done():
            return True
    return done()


def _result_stamp(status) -> int:
    """The stamp of the state a plan_result is about (-1 where it names none): ``stamped``'s ``stamp_of``."""
    from rgg_ros.interface.messages import status_values
    from rgg_ros.interface.topics import PlanKeys

    return int(status_values(status).get(PlanKeys.START_STAMP, -1))


@pytest.fixture
def publish_until():
    return _publish_until


@pytest.fixture
def result_stamp():
    return _result_stamp
