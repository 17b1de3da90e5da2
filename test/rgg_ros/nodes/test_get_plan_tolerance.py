"""GetPlan's ``tolerance`` and the identity of every GetPlan answer, seen by a standard rclpy client.

U-Maze (the tiny bundle's map): wall cell (2, 2) is the box x, y in [-0.5, 0.5]; its east
neighbour (2, 3) and its north neighbour (1, 2) are open. A goal at (0.3, 0.0) is 0.2 m from the
free face x = 0.5; one at (0.0, 0.1) is 0.4 m from y = 0.5, its nearest free face.
"""
import threading

from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.srv import GetPlan

from rgg_ros.harness.ros_waits import call_service
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile
from rgg_ros.interface.topics import PlanKeys, PlanResultCode

# Fast DDS computes ports for domain ids up to 232 only; a later test may reuse an earlier one's
TOLERANCE_DOMAIN, PARAMETER_DOMAIN, IDENTITY_DOMAIN = 230, 231, 232
PRESET_DOMAIN = TOLERANCE_DOMAIN
FAST = {"sampler": "ddim", "n_steps": 2}
START, FREE_GOAL = (-1.0, -1.0), (1.0, 1.0)
NEAR_WALL_GOAL, DEEP_WALL_GOAL = (0.3, 0.0), (0.0, 0.1)
TIMEOUT_S = 30.0


class ResultsByResponseStamp:
    """plan_result statuses keyed by the stamp of the Path each GetPlan caller got."""

    def __init__(self, node):
        self.found, self._cond = {}, threading.Condition()
        node.create_subscription(DiagnosticStatus, itf.PLAN_RESULT.name, self._on, qos_profile(itf.PLAN_RESULT))

    def _on(self, msg):
        values = {kv.key: kv.value for kv in msg.values}
        if PlanKeys.RESPONSE_STAMP in values:
            with self._cond:
                self.found[int(values[PlanKeys.RESPONSE_STAMP])] = (msg, values)
                self._cond.notify_all()

    def wait(self, stamp):
        with self._cond:
            assert self._cond.wait_for(lambda: stamp in self.found, TIMEOUT_S), f"no result with response stamp {stamp}"
            return self.found[stamp]


def get_plan(client_node, goal, stamp=0, tolerance=0.0):
    client = client_node.create_client(GetPlan, itf.GET_PLAN_SERVICE)
    assert client.wait_for_service(timeout_sec=TIMEOUT_S)
    request = GetPlan.Request(start=cv.goal_msg(START, stamp, "map"), goal=cv.goal_msg(goal, stamp, "map"),
                              tolerance=float(tolerance))
    response = call_service(client, request, TIMEOUT_S)
    assert response is not None, "get_plan did not answer"
    return response.plan


def last_xy(path):
    p = path.poses[-1].pose.position
    return p.x, p.y


def test_get_plan_tolerance_moves_a_goal_in_a_wall_to_the_nearest_free_goal_or_names_the_distance(
        planner_in_process, tiny_bundle):
    with planner_in_process(TOLERANCE_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        results = ResultsByResponseStamp(client)
        free = get_plan(client, FREE_GOAL, tolerance=0.3)
        _, values = results.wait(cv.stamp_to_ns(free.header.stamp))
        assert int(values[PlanKeys.CODE]) == PlanResultCode.NONE and PlanKeys.GOAL_MOVED_M not in values
        assert last_xy(free) == (1.0, 1.0)

        moved = get_plan(client, NEAR_WALL_GOAL, tolerance=0.3)
        status, values = results.wait(cv.stamp_to_ns(moved.header.stamp))
        assert int(values[PlanKeys.CODE]) == PlanResultCode.NONE, values
        assert abs(float(values[PlanKeys.GOAL_MOVED_M]) - 0.2) < 1e-3
        assert "goal moved 0.200 m to the nearest free goal" in status.message
        x, y = last_xy(moved)
        assert 0.5 <= x < 0.5 + 1e-3 and abs(y) < 1e-6, (x, y)

        refused = get_plan(client, DEEP_WALL_GOAL, tolerance=0.3)
        assert refused.poses == []
        status, values = results.wait(cv.stamp_to_ns(refused.header.stamp))
        assert int(values[PlanKeys.CODE]) == PlanResultCode.GOAL_OCCUPIED
        assert "the nearest free goal is 0.4 m away, beyond tolerance 0.3" in values[PlanKeys.REASON]

        nan = get_plan(client, NEAR_WALL_GOAL, tolerance=float("nan"))
        _, values = results.wait(cv.stamp_to_ns(nan.header.stamp))
        assert int(values[PlanKeys.CODE]) == PlanResultCode.INVALID_INPUT and "tolerance" in values[PlanKeys.REASON]


def test_the_tolerance_parameter_applies_where_the_call_gives_none(planner_in_process, tiny_bundle):
    with planner_in_process(PARAMETER_DOMAIN, bundle=str(tiny_bundle), tolerance=0.25, **FAST) as (ros, node, client):
        results = ResultsByResponseStamp(client)
        moved = get_plan(client, NEAR_WALL_GOAL)
        _, values = results.wait(cv.stamp_to_ns(moved.header.stamp))
        assert int(values[PlanKeys.CODE]) == PlanResultCode.NONE and values[PlanKeys.TOLERANCE] == "0.25"
        refused = get_plan(client, NEAR_WALL_GOAL, tolerance=0.1)     # the call's own, smaller
        _, values = results.wait(cv.stamp_to_ns(refused.header.stamp))
        assert int(values[PlanKeys.CODE]) == PlanResultCode.GOAL_OCCUPIED and "beyond tolerance 0.1" in values[PlanKeys.REASON]


def test_two_calls_stamped_zero_are_each_matched_to_their_own_result(planner_in_process, tiny_bundle):
    with planner_in_process(IDENTITY_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        results = ResultsByResponseStamp(client)
        planned, refused = get_plan(client, FREE_GOAL), get_plan(client, DEEP_WALL_GOAL)
        stamps = cv.stamp_to_ns(planned.header.stamp), cv.stamp_to_ns(refused.header.stamp)
        assert 0 not in stamps and stamps[0] != stamps[1]
        assert planned.poses and not refused.poses
        assert planned.header.frame_id == refused.header.frame_id == "map"
        _, ok = results.wait(stamps[0])
        _, no = results.wait(stamps[1])
        assert int(ok[PlanKeys.CODE]) == PlanResultCode.NONE and ok[PlanKeys.REQUESTED_GOAL] == "[1.0000, 1.0000]"
        assert int(no[PlanKeys.CODE]) == PlanResultCode.GOAL_OCCUPIED
        assert no[PlanKeys.REQUESTED_GOAL] == "[0.0000, 0.1000]" and no[PlanKeys.GOAL_FRAME] == "map"
        assert int(no[PlanKeys.GOAL_STAMP]) == int(ok[PlanKeys.GOAL_STAMP]) == 0
        assert int(ok[PlanKeys.PLAN_ID]) != int(no[PlanKeys.PLAN_ID])


def test_the_fast_preset_parameter_configures_gap_rank_and_reads_back_what_runs(planner_in_process, tiny_bundle):
    from rgg_ros.planner_config import PRESETS

    settings = dict(PRESETS["fast"].settings)
    with planner_in_process(PRESET_DOMAIN, bundle=str(tiny_bundle), preset="fast", **FAST) as (ros, node, client):
        for name in ("method", "n_samples", "restorations", "restoration_steps"):
            assert node.get_parameter(name).value == settings[name], name
        ranker = node._session.planner.selection.ranker   # the gap the plans are ranked by
        assert (ranker.cfg.n_samples, ranker.cfg.n_steps) == (settings["restorations"], settings["restoration_steps"])
        plan = get_plan(client, FREE_GOAL)
        assert plan.poses
