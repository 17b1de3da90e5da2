"""planner_node in its own process survives what a lifecycle client may do to it."""
import threading

from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from nav_msgs.srv import GetPlan
from rclpy import create_node
from rclpy.qos import QoSProfile

from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import call_service, lifecycle_state, wait_until_active
from rgg_ros.interface import topics as itf
from sim_bridge.nodes.conversions import goal_msg

INVALID_TRANSITION_DOMAIN, DEACTIVATE_DOMAIN = 182, 183
FAST = {"sampler": "ddim", "n_steps": 2}
# A refused transition is answered at once; PROMPT_S leaves room for a loaded machine.
STARTUP_S, CALL_S, PROMPT_S = 60.0, 30.0, 3.0
IN_FLIGHT = 20
UNKNOWN_TRANSITION = 250


def get_plan(stamp=0):
    return GetPlan.Request(start=goal_msg((-1.0, -1.0), stamp, "map"), goal=goal_msg((1.0, 1.0), stamp, "map"))


def change_state(node, transition, timeout_s):
    """``transition``: an id, or a Transition (for a label)."""
    client = node.create_client(ChangeState, f"/{itf.PLANNER_NODE_NAME}/change_state")
    assert client.wait_for_service(timeout_sec=CALL_S)
    if isinstance(transition, int):
        transition = Transition(id=transition)
    return call_service(client, ChangeState.Request(transition=transition), timeout_s)


def test_an_invalid_transition_is_refused_at_once_reported_and_the_node_keeps_serving(tiny_bundle, tmp_path, inbox):
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, {"bundle": str(tiny_bundle), **FAST},
                          INVALID_TRANSITION_DOMAIN, tmp_path / "planner_node.log")
    invalid = (Transition.TRANSITION_ACTIVATE, Transition.TRANSITION_CONFIGURE, UNKNOWN_TRANSITION,
               Transition(label="fly"))
    with spinning_context(INVALID_TRANSITION_DOMAIN) as ros, planner:
        client = ros.add(create_node("lifecycle_client", context=ros.context))
        diagnostics = inbox(client, itf.DIAGNOSTICS)
        assert wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_S, alive=lambda: planner.running), planner.log_tail()
        for transition in invalid:   # none of them exists in state active
            response = change_state(client, transition, PROMPT_S)
            assert response is not None, f"no answer to {transition}\n{planner.log_tail()}"
            assert not response.success and planner.running, planner.log_tail()
        assert lifecycle_state(client, itf.PLANNER_NODE_NAME) == "active"
        refused = lambda msgs: [s for m in msgs for s in m.status
                                if s.name == itf.PLANNER_STATUS_NAME and "change_state refused" in s.message]
        statuses = refused(diagnostics.wait(lambda msgs: len(refused(msgs)) == len(invalid), CALL_S))
        assert all(s.level == DiagnosticStatus.ERROR for s in statuses)
        assert "not available in state active (available: deactivate (4), shutdown (7))" in statuses[0].message
        plans = client.create_client(GetPlan, itf.GET_PLAN_SERVICE)
        assert plans.wait_for_service(timeout_sec=CALL_S)
        assert call_service(plans, get_plan(), CALL_S).plan.poses


def test_deactivate_while_calls_are_in_flight_answers_them_all(tiny_bundle, tmp_path):
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, {"bundle": str(tiny_bundle), "n_samples": 16},
                          DEACTIVATE_DOMAIN, tmp_path / "planner_node.log")
    with spinning_context(DEACTIVATE_DOMAIN) as ros, planner:
        client = ros.add(create_node("lifecycle_client", context=ros.context))
        assert wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_S, alive=lambda: planner.running), planner.log_tail()
        plans = client.create_client(GetPlan, itf.GET_PLAN_SERVICE, qos_profile=QoSProfile(depth=IN_FLIGHT))
        assert plans.wait_for_service(timeout_sec=CALL_S)
        answered = threading.Semaphore(0)
        futures = [plans.call_async(get_plan(i)) for i in range(IN_FLIGHT)]
        for f in futures:
            f.add_done_callback(lambda _: answered.release())
        assert change_state(client, Transition.TRANSITION_DEACTIVATE, CALL_S).success
        for _ in futures:
            assert answered.acquire(timeout=CALL_S), f"a call in flight was never answered\n{planner.log_tail()}"
        assert planner.running, planner.log_tail()
        assert change_state(client, Transition.TRANSITION_ACTIVATE, CALL_S).success
        assert call_service(plans, get_plan(), CALL_S).plan.poses
    assert planner.returncode == 0, planner.log_tail()
