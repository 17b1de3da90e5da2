"""planner_node in its own process survives what a lifecycle client may do to it."""
import threading
import time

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
from rgg_ros.interface.messages import goal_msg

INVALID_TRANSITION_DOMAIN, DEACTIVATE_DOMAIN, CANCEL_DOMAIN, MANAGED_DOMAIN = 182, 183, 186, 187
FAST = {"sampler": "ddim", "n_steps": 2}
# A refused transition is answered at once; PROMPT_S leaves room for a loaded machine.
STARTUP_S, CALL_S, PROMPT_S = 60.0, 30.0, 3.0
IN_FLIGHT = 20
REFERENCE_STAMP = 100
UNKNOWN_TRANSITION = 250


def get_plan(stamp=0):
    return GetPlan.Request(start=goal_msg((-1.0, -1.0), stamp, "map"), goal=goal_msg((1.0, 1.0), stamp, "map"))


def timed_plan(client, planner):
    t0 = time.monotonic()
    assert call_service(client, get_plan(REFERENCE_STAMP), CALL_S).plan.poses, planner.log_tail()
    return time.monotonic() - t0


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


def test_deactivate_mid_plan_stops_the_plan_promptly_and_answers_every_request_once(tmp_path):
    """A slow plan (64 DDPM candidates over 64 steps: about 2 s on one core) is in progress, a newer
    goal and a GetPlan call wait behind it; the deactivate returns in under half the time a whole plan
    takes on this machine now, and each of the three stamps gets exactly one result on plan_result
    (INACTIVE, or BUSY for the superseded goal)."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry

    from rgg_ros.interface.messages import odometry_msg

    slow = {"bundle": "maze2d-umaze", "method": "diffuser", "sampler": "ddpm", "n_steps": 0, "n_samples": 64}
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, slow, CANCEL_DOMAIN, tmp_path / "planner_node.log")
    with spinning_context(CANCEL_DOMAIN) as ros, planner:
        client = ros.add(create_node("lifecycle_client", context=ros.context))
        assert wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_S, alive=lambda: planner.running), planner.log_tail()
        plans = client.create_client(GetPlan, itf.GET_PLAN_SERVICE)
        assert plans.wait_for_service(timeout_sec=CALL_S)
        # a whole plan, timed on this machine under its present load: the bound below is relative,
        # since a loaded machine slows the plan and the deactivate alike (the faster of two: the
        # first plan also warms the model up)
        whole_plan_s = min(timed_plan(plans, planner) for _ in range(2))
        results, cond = [], threading.Condition()

        def on_result(msg):
            with cond:
                result = {kv.key: kv.value for kv in msg.values}
                if int(result[itf.PlanKeys.GOAL_STAMP]) != REFERENCE_STAMP:
                    results.append(result)
                cond.notify_all()
        client.create_subscription(DiagnosticStatus, itf.PLAN_RESULT.name, on_result, QoSProfile(depth=50))
        goals = client.create_publisher(PoseStamped, itf.GOAL_POSE.name, QoSProfile(depth=10))
        odom = client.create_publisher(Odometry, itf.ODOM.name, QoSProfile(depth=10))
        for _ in range(10):                               # discovery, and the robot's pose to start from
            odom.publish(odometry_msg((-1.0, -1.0, 0.0, 0.0), time.time_ns(), "map", "base_link"))
            time.sleep(0.1)
        goals.publish(goal_msg((1.0, 1.0), 101, "map"))   # planning starts on this one
        time.sleep(0.3)
        goals.publish(goal_msg((1.0, 1.0), 102, "map"))   # waits behind it
        call = plans.call_async(get_plan(103))            # and so does a GetPlan caller
        time.sleep(0.2)                                   # the plan has about 3/4 of its time left
        t0 = time.monotonic()
        assert change_state(client, Transition.TRANSITION_DEACTIVATE, CALL_S).success
        took = time.monotonic() - t0
        with cond:
            cond.wait_for(lambda: {101, 102, 103} <= {int(r[itf.PlanKeys.GOAL_STAMP]) for r in results}, CALL_S)
        deadline = time.monotonic() + CALL_S
        while not call.done() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)                                   # a second result, were there one, would be here
        assert call.done(), planner.log_tail()
        by_stamp = {}
        for r in results:
            by_stamp.setdefault(int(r[itf.PlanKeys.GOAL_STAMP]), []).append(r)
        assert sorted(by_stamp) == [101, 102, 103], (results, planner.log_tail())
        assert all(len(v) == 1 for v in by_stamp.values()), by_stamp
        assert by_stamp[101][0][itf.PlanKeys.RESULT] == "INACTIVE", (by_stamp[101], planner.log_tail())
        assert by_stamp[103][0][itf.PlanKeys.RESULT] == "INACTIVE", by_stamp
        assert took < 0.5 * whole_plan_s, f"deactivate took {took:.1f} s, a whole plan {whole_plan_s:.1f} s\n{planner.log_tail()}"
        assert "did not finish" not in planner.log_tail()
    assert planner.returncode == 0, planner.log_tail()


def test_by_default_the_node_waits_for_a_lifecycle_manager_to_configure_and_activate_it(tiny_bundle, tmp_path):
    """As Nav2's lifecycle_manager drives its servers: the node starts unconfigured (autostart is
    false unless set), then configure and activate from a manager's change_state calls succeed."""
    import time

    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, {"bundle": str(tiny_bundle), "autostart": False,
                                                                  **FAST}, MANAGED_DOMAIN, tmp_path / "planner_node.log")
    with spinning_context(MANAGED_DOMAIN) as ros, planner:
        manager = ros.add(create_node("lifecycle_manager", context=ros.context))
        deadline = time.monotonic() + STARTUP_S
        state = None
        while state is None and time.monotonic() < deadline and planner.running:
            state = lifecycle_state(manager, itf.PLANNER_NODE_NAME, timeout_s=2.0)
        assert state == "unconfigured", (state, planner.log_tail())
        assert change_state(manager, Transition.TRANSITION_CONFIGURE, CALL_S).success, planner.log_tail()
        assert change_state(manager, Transition.TRANSITION_ACTIVATE, CALL_S).success, planner.log_tail()
        assert lifecycle_state(manager, itf.PLANNER_NODE_NAME) == "active"
        plans = manager.create_client(GetPlan, itf.GET_PLAN_SERVICE)
        assert plans.wait_for_service(timeout_sec=CALL_S)
        assert call_service(plans, get_plan(), CALL_S).plan.poses
    assert planner.returncode == 0, planner.log_tail()


def test_sigterm_ends_the_planner_within_two_seconds_unconfigured_and_active(tiny_bundle, tmp_path):
    import signal
    import time

    for autostart, state in ((False, "unconfigured"), (True, "active")):
        planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, {"bundle": str(tiny_bundle), "autostart": autostart,
                                                                      **FAST}, MANAGED_DOMAIN, tmp_path / f"{state}.log")
        with spinning_context(MANAGED_DOMAIN) as ros, planner:
            client = ros.add(create_node("watcher", context=ros.context))
            deadline = time.monotonic() + STARTUP_S
            while lifecycle_state(client, itf.PLANNER_NODE_NAME, timeout_s=2.0) != state:
                assert time.monotonic() < deadline and planner.running, planner.log_tail()
            t0 = time.monotonic()
            planner.proc.send_signal(signal.SIGTERM)
            planner.proc.wait(CALL_S)
            assert time.monotonic() - t0 < 2.0 and planner.returncode == 0, (state, planner.log_tail())
            assert "Traceback" not in planner.log_tail()
