"""What planner_node's two front-ends share: the ROS entities each creates on the node, and how
each answers the node's lifecycle.

A front-end is chosen once, at configure, from the bundle's domain: ``pose_frontend`` for a task
planned from poses (Maze2D), ``state_frontend`` for a goal-less one planned from every received
state (locomotion, stacking). It is built in two steps: from the planner and ``state_input``,
where it refuses what its task cannot take (ValueError, so configure fails naming it), then
``configure`` with the node, once the node serves, where it creates its own publishers. The node
keeps the lifecycle, the parameters, the planning thread and the results; the front-end owns its
subscriptions (made at activate, destroyed at deactivate), its outputs, the requests it builds
and how a plan goes out.
"""
from __future__ import annotations

from typing import Callable

from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile, reader_profile

JOINT_STATES_INPUT = itf.JOINT_STATES.name   # state_input: states from sensor_msgs/JointState


def joint_states_refusal(planner) -> str:
    """Why ``state_input:=joint_states`` cannot configure a bundle whose task does not read them."""
    return (f"state_input {JOINT_STATES_INPUT}: {planner.config.env} does not plan from joint_states; "
            f"use state_input {itf.OBSERVATION.name}")


class Frontend:
    """The entity bookkeeping of a front-end; the front-ends add their inputs, outputs and plans."""

    def configure(self, node, session, settings: Callable, tf, callback_group) -> None:
        """Bind to ``node`` serving ``session``: ``settings()`` the parameters read for every
        plan, ``tf`` the node's transform buffer (None without tf2_msgs), ``callback_group`` the
        node's for topic callbacks."""
        self._node, self._session, self._settings, self._tf = node, session, settings, tf
        self._group = callback_group
        self._outputs, self._inputs = [], []
        self._create_outputs()

    def _create_outputs(self) -> None:
        """The front-end's own lifecycle publishers (beside the node's ``PlanOutputs``)."""

    def _publisher(self, msg_type, topic: itf.Topic):
        publisher = self._node.create_lifecycle_publisher(msg_type, topic.name, qos_profile(topic))
        self._outputs.append(publisher)
        return publisher

    def _subscribe(self, msg_type, topic: itf.Topic, callback) -> None:
        self._inputs.append(self._node.create_subscription(msg_type, topic.name, callback, reader_profile(topic),
                                                           callback_group=self._group))

    def release_inputs(self) -> None:
        for subscription in self._inputs:
            self._node.destroy_subscription(subscription)
        self._inputs = []

    def release_outputs(self) -> None:
        for publisher in self._outputs:
            self._node.destroy_lifecycle_publisher(publisher)
        self._outputs = []

    def _plan_id(self) -> int:
        return self._node.next_plan_id()

    def _now_ns(self) -> int:
        return self._node.get_clock().now().nanoseconds

    # ------------------------------------------------------------------ what each front-end says
    def activate(self) -> str:
        """Subscribe the inputs; the line the node logs once active."""
        raise NotImplementedError

    def forget(self) -> None:
        """After deactivate (the planning thread stopped): drop what the inputs left behind."""

    def pose_requests_refusal(self, what: str) -> str | None:
        """Why ``what`` (get_plan, a Nav2 action, goal_pose) cannot be planned here, or None."""
        raise NotImplementedError

    def plan(self, request) -> tuple:
        """On the planning thread: (session, outcome, the Path a caller is answered with, or None)."""
        raise NotImplementedError

    def publish(self, job) -> None:
        """After the job is done (a caller already answered): the plan on the topics, its result."""
        raise NotImplementedError
