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


class Inbox:
    """Messages of one topic as they arrive; ``wait(predicate)`` blocks until one satisfies it."""

    def __init__(self, node, msg_type, topic, qos):
        import threading

        self.messages = []
        self._cond = threading.Condition()
        node.create_subscription(msg_type, topic, self._on, qos)

    def _on(self, msg):
        with self._cond:
            self.messages.append(msg)
            self._cond.notify_all()

    def wait(self, predicate=lambda msgs: bool(msgs), timeout_s=30.0):
        with self._cond:
            assert self._cond.wait_for(lambda: predicate(self.messages), timeout_s), "timed out waiting for messages"
            return list(self.messages)


@pytest.fixture
def inbox():
    """``inbox(node, topic)`` for one of our interface topics (its type and QoS)."""
    from rgg_ros.harness.bag_recorder import message_class
    from rgg_ros.interface.qos import qos_profile

    return lambda node, topic: Inbox(node, message_class(topic.msgtype), topic.name, qos_profile(topic))


def plan_statuses(diagnostics_msgs):
    """The planner's per-plan statuses, in order, from a list of DiagnosticArray messages."""
    from rgg_ros.interface.topics import PLAN_STATUS_NAME

    return [s for m in diagnostics_msgs for s in m.status if s.name == PLAN_STATUS_NAME]


@pytest.fixture
def statuses_of():
    return plan_statuses
