"""Every request gets a result with a code on plan_result, matched by its goal's header stamp."""
import threading

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.srv import GetPlan
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile

from rgg_ros.harness.ros_waits import call_service
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile
from rgg_ros.interface.topics import PlanKeys, PlanResultCode
from rgg_ros.interface.messages import goal_msg

RESULT_DOMAIN, REJECTION_DOMAIN, BURST_DOMAIN, STARTUP_DOMAIN = 178, 179, 180, 181
FAST = {"sampler": "ddim", "n_steps": 2}
START, GOAL, WALL = (-1.0, -1.0), (1.0, 1.0), (0.0, 0.0)
TIMEOUT_S = 30.0
BURST = 30
# A burst's last answers come after the others are planned, and the in-process client shares the
# node's executor threads: on a loaded 2-core machine the slowest took over 30 s.
BURST_TIMEOUT_S = 90.0


class Results:
    """plan_result statuses by goal stamp."""

    def __init__(self, node):
        self.by_stamp, self._cond = {}, threading.Condition()
        node.create_subscription(DiagnosticStatus, itf.PLAN_RESULT.name, self._on, qos_profile(itf.PLAN_RESULT))

    def _on(self, msg):
        values = {kv.key: kv.value for kv in msg.values}
        with self._cond:
            self.by_stamp[int(values[PlanKeys.GOAL_STAMP])] = (msg, values)
            self._cond.notify_all()

    def wait(self, stamp, timeout_s=TIMEOUT_S):
        with self._cond:
            assert self._cond.wait_for(lambda: stamp in self.by_stamp, timeout_s), f"no result for stamp {stamp}"
            return self.by_stamp[stamp]


def request(stamp, start=START, goal=GOAL, frame="map"):
    return GetPlan.Request(start=goal_msg(start, stamp, "map"), goal=goal_msg(goal, stamp, frame))


def call(client_node, req):
    client = client_node.create_client(GetPlan, itf.GET_PLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=TIMEOUT_S)
    response = call_service(client, req, TIMEOUT_S)
    assert response is not None, "get_plan did not answer"
    return response.plan


def test_each_get_plan_call_has_a_coded_result_matched_by_its_goal_stamp(planner_in_process, tiny_bundle):
    cases = [(dict(), PlanResultCode.NONE), (dict(goal=WALL), PlanResultCode.GOAL_OCCUPIED),
             (dict(start=WALL), PlanResultCode.START_OCCUPIED), (dict(goal=(0.0, -7.0)), PlanResultCode.GOAL_OUTSIDE_MAP),
             (dict(goal=(np.nan, 1.0)), PlanResultCode.INVALID_INPUT), (dict(frame="odom"), PlanResultCode.TF_ERROR)]
    with planner_in_process(RESULT_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        results = Results(client)
        for i, (kw, code) in enumerate(cases):
            stamp = 1_000_000_000 + i
            path = call(client, request(stamp, **kw))
            status, values = results.wait(stamp)
            assert int(values[PlanKeys.CODE]) == code, (kw, values)
            assert values[PlanKeys.RESULT] == itf.RESULT_NAMES[code]
            assert bool(path.poses) == (code == PlanResultCode.NONE)
            if code:
                assert status.message.startswith("no plan") and values[PlanKeys.REASON]


def test_rejection_replans_then_refuses_or_warns_as_asked(planner_in_process, tiny_bundle_with_gap):
    with planner_in_process(REJECTION_DOMAIN, bundle=str(tiny_bundle_with_gap), method="rgg", n_samples=2,
                            gap_threshold=1e-9, max_replans=2, on_rejection="refuse", **FAST) as (ros, node, client):
        results = Results(client)
        assert call(client, request(11)).poses == []
        _, values = results.wait(11)
        assert int(values[PlanKeys.CODE]) == PlanResultCode.NO_VALID_PATH and "in 3 attempts" in values[PlanKeys.REASON]
        assert node.set_parameters([Parameter("on_rejection", value="warn")])[0].successful
        assert call(client, request(12)).poses
        status, values = results.wait(12)
        assert int(values[PlanKeys.CODE]) == PlanResultCode.NONE and int(values[PlanKeys.ATTEMPTS]) == 3
        assert status.level == DiagnosticStatus.WARN and "serving the best" in status.message
        assert not node.set_parameters([Parameter("on_rejection", value="maybe")])[0].successful


def test_a_burst_of_calls_is_answered_every_one_with_a_plan_or_busy(planner_in_process, tiny_bundle):
    with planner_in_process(BURST_DOMAIN, bundle=str(tiny_bundle), n_samples=8, **FAST) as (ros, node, client):
        results = Results(client)
        # The client's own response queue must hold the burst too (rclpy's default keeps 10).
        cl = client.create_client(GetPlan, itf.GET_PLAN_SERVICE, qos_profile=QoSProfile(depth=BURST))
        assert cl.wait_for_service(timeout_sec=TIMEOUT_S)
        done = threading.Semaphore(0)
        futures = [cl.call_async(request(100 + i)) for i in range(BURST)]
        for f in futures:
            f.add_done_callback(lambda _: done.release())
        for _ in futures:
            assert done.acquire(timeout=BURST_TIMEOUT_S), "a call was never answered"
        codes = [int(results.wait(100 + i)[1][PlanKeys.CODE]) for i in range(BURST)]
        assert set(codes) <= {PlanResultCode.NONE, PlanResultCode.BUSY} and PlanResultCode.NONE in codes
        planned = [bool(f.result().plan.poses) for f in futures]
        assert planned == [c == PlanResultCode.NONE for c in codes]


def test_startup_parameters_get_the_checks_of_runtime_sets(tiny_bundle):
    from rgg_ros.harness.ros_context import spinning_context
    from rgg_ros.nodes.planner_node import PlannerNode

    with spinning_context(STARTUP_DOMAIN) as ros:
        for bad in ({"method": "dg"}, {"seed": -1}, {"frame_id": ""}, {"max_replans": 99}):
            node = PlannerNode(context=ros.context, parameter_overrides=[
                Parameter(k, value=v) for k, v in {"bundle": str(tiny_bundle), **FAST, **bad}.items()])
            try:
                assert not node.autostart(), f"{bad} went active"
            finally:
                node.release()
                node.destroy_node()
