"""Nav2's planner actions, called as bt_navigator and nav2_simple_commander call them: an outside
rclpy node with ``ActionClient(node, ComputePathToPose, "compute_path_to_pose")`` over DDS, the
real planner (the shipped U-Maze bundle and its gap predictor) behind it."""
import threading
import time

import numpy as np
import pytest

pytest.importorskip("nav2_msgs.action", reason="nav2_msgs is not importable here (make setup builds it: "
                                               "scripts/build_interfaces.sh); the Nav2 actions are not served")

from action_msgs.msg import GoalStatus  # noqa: E402
from nav2_msgs.action import ComputePathThroughPoses, ComputePathToPose  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from rgg_ros.interface.messages import goal_msg, odometry_msg, path_xy  # noqa: E402
from rgg_ros.nodes.nav2_actions import COMPUTE_PATH_TO_POSE  # noqa: E402
from rgg_ros.interface import topics as itf  # noqa: E402
from rgg_ros.harness.ros_waits import wait_for_subscribers  # noqa: E402

NAV2_DOMAIN = 191
# DDPM over all 64 steps of the shipped U-Maze model: one candidate plans in about 0.2 s on one
# core, 64 (the most n_samples takes) in about 1.6 s; a cancel stops it within one step (~25 ms).
SERVED = {"bundle": "maze2d-umaze", "method": "diffuser", "sampler": "ddpm", "n_steps": 0}
SLOW_SAMPLES = 64
START, GOAL, WALL = (-1.0, -1.0), (1.0, 1.0), (0.0, 0.0)
VIA = ((1.0, -1.0), (1.0, 1.0))      # the U's two far corners
TIMEOUT_S = 30.0
NEAR_M = 0.15


@pytest.fixture(scope="module")
def nav2_planner():
    """(planner node, outside client node, its two action clients), the node active on its own
    domain and spun by an executor as its main() spins it (the blocking action callbacks need
    its threads); the client on the harness's executor."""
    import rclpy
    from rclpy.executors import MultiThreadedExecutor

    from rgg_ros.harness.ros_context import spinning_context
    from rgg_ros.nodes.planner_node import EXECUTOR_THREADS, PlannerNode

    with spinning_context(NAV2_DOMAIN) as ros:
        node = PlannerNode(context=ros.context, parameter_overrides=[Parameter(k, value=v) for k, v in SERVED.items()])
        executor = MultiThreadedExecutor(num_threads=EXECUTOR_THREADS, context=ros.context)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        try:
            assert node.autostart(), "planner node did not reach active"
            spinner.start()
            client = ros.add(rclpy.create_node("nav2_client", context=ros.context))
            to_pose = ActionClient(client, ComputePathToPose, "compute_path_to_pose")
            through = ActionClient(client, ComputePathThroughPoses, "compute_path_through_poses")
            for action in (to_pose, through):
                assert action.wait_for_server(timeout_sec=TIMEOUT_S), "action server not discovered"
            yield node, client, to_pose, through
        finally:
            node.release()
            executor.shutdown()


def set_samples(node, n: int) -> None:
    assert all(r.successful for r in node.set_parameters([Parameter("n_samples", value=n)])), n


def wait(future, timeout_s=TIMEOUT_S):
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    assert done.wait(timeout_s) or future.done(), "no answer in time"
    return future.result()


def send(action, goal):
    """(goal status, result) of one goal, sent and awaited as bt_navigator does."""
    handle = wait(action.send_goal_async(goal))
    assert handle.accepted, "goal rejected"
    answer = wait(handle.get_result_async())
    return answer.status, answer.result


def to_pose_goal(goal=GOAL, start=START, planner_id="", use_start=True, frame="map"):
    stamp = time.time_ns()
    return ComputePathToPose.Goal(goal=goal_msg(goal, stamp, frame), start=goal_msg(start, stamp, "map"),
                                  planner_id=planner_id, use_start=use_start)


def seconds(duration) -> float:
    return duration.sec + duration.nanosec * 1e-9


def test_a_free_goal_gets_a_path_from_the_start_to_it(nav2_planner):
    _, _, to_pose, _ = nav2_planner
    t0 = time.perf_counter()
    status, result = send(to_pose, to_pose_goal())
    took = time.perf_counter() - t0
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
    assert result.error_code == ComputePathToPose.Result.NONE and result.error_msg == ""
    xy = path_xy(result.path)
    assert len(xy) > 1 and result.path.header.frame_id == "map"
    assert np.linalg.norm(xy[0] - START) < NEAR_M and np.linalg.norm(xy[-1] - GOAL) < NEAR_M
    assert 0.0 < seconds(result.planning_time) <= took


def test_a_goal_in_a_wall_is_goal_occupied_with_the_reason(nav2_planner):
    _, _, to_pose, _ = nav2_planner
    status, result = send(to_pose, to_pose_goal(goal=WALL))
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == ComputePathToPose.Result.GOAL_OCCUPIED == 206
    assert "wall" in result.error_msg and not result.path.poses


def test_use_start_false_plans_from_the_newest_odometry(nav2_planner):
    _, client, to_pose, _ = nav2_planner
    odom = client.create_publisher(Odometry, itf.ODOM.name, 10)
    assert wait_for_subscribers(odom, timeout_s=TIMEOUT_S)
    robot = (1.0, -1.0)
    for _ in range(5):     # the planner reads odometry best-effort: a robot publishes it all the time
        odom.publish(odometry_msg([*robot, 0.0, 0.0], time.time_ns(), "map", "base_link"))
        time.sleep(0.05)
    # the start field says elsewhere: with use_start false it is ignored
    status, result = send(to_pose, to_pose_goal(goal=GOAL, start=START, use_start=False))
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
    assert np.linalg.norm(path_xy(result.path)[0] - robot) < NEAR_M


def test_planner_id_selects_a_method_and_an_unknown_one_is_invalid_planner(nav2_planner):
    node, _, to_pose, _ = nav2_planner
    status, result = send(to_pose, to_pose_goal(planner_id="gap-rank"))
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
    assert node.planner_ids.session_for("gap-rank").method == "gap-rank"
    status, result = send(to_pose, to_pose_goal(planner_id="GridBased"))   # Nav2's default planner's id
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == ComputePathToPose.Result.INVALID_PLANNER == 201
    assert "GridBased" in result.error_msg and "rgg" in result.error_msg    # names the ids there are


def test_through_two_poses_is_one_path_passing_both(nav2_planner):
    _, _, _, through = nav2_planner
    stamp = time.time_ns()
    goal = ComputePathThroughPoses.Goal(goals=[goal_msg(p, stamp, "map") for p in VIA],
                                        start=goal_msg(START, stamp, "map"), use_start=True)
    status, result = send(through, goal)
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
    assert result.error_code == ComputePathThroughPoses.Result.NONE
    xy = path_xy(result.path)
    assert np.linalg.norm(xy[0] - START) < NEAR_M and np.linalg.norm(xy[-1] - VIA[-1]) < NEAR_M
    nearest_to_first = np.min(np.linalg.norm(xy - VIA[0], axis=1))
    assert nearest_to_first < NEAR_M, f"the path passes {nearest_to_first:.2f} m from the first via-pose"
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    assert steps.max() < 0.5, "the legs are not joined where one ends"


def test_through_poses_codes_are_its_own_numbering(nav2_planner):
    _, _, _, through = nav2_planner
    stamp = time.time_ns()
    status, result = send(through, ComputePathThroughPoses.Goal(goals=[], start=goal_msg(START, stamp, "map"),
                                                                use_start=True))
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == ComputePathThroughPoses.Result.NO_VIAPOINTS_GIVEN == 309
    goal = ComputePathThroughPoses.Goal(goals=[goal_msg(VIA[0], stamp, "map"), goal_msg(WALL, stamp, "map")],
                                        start=goal_msg(START, stamp, "map"), use_start=True)
    status, result = send(through, goal)
    assert status == GoalStatus.STATUS_ABORTED
    assert result.error_code == ComputePathThroughPoses.Result.GOAL_OCCUPIED == 306
    assert "leg 2 of 2" in result.error_msg and "wall" in result.error_msg


def timed_plan(to_pose):
    t0 = time.perf_counter()
    status, result = send(to_pose, to_pose_goal())
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg
    return time.perf_counter() - t0


def test_cancel_stops_the_plan_in_progress(nav2_planner):
    node, _, to_pose, _ = nav2_planner
    set_samples(node, SLOW_SAMPLES)
    try:
        # a whole slow plan timed under this machine's present load (the faster of two, the first
        # warms the larger batch up): the bound below is relative to it
        whole_plan_s = min(timed_plan(to_pose) for _ in range(2))
        handle = wait(to_pose.send_goal_async(to_pose_goal()))
        assert handle.accepted
        time.sleep(0.3)                       # planning has started
        t0 = time.perf_counter()
        wait(handle.cancel_goal_async())
        answer = wait(handle.get_result_async())
        took = time.perf_counter() - t0
    finally:
        set_samples(node, 0)
    assert answer.status == GoalStatus.STATUS_CANCELED, answer.result.error_msg
    assert "cancel" in answer.result.error_msg and not answer.result.path.poses
    assert took < 0.5 * whole_plan_s, f"the cancel took {took:.2f} s, a whole plan {whole_plan_s:.2f} s"
    status, result = send(to_pose, to_pose_goal())     # and the planner serves the next goal
    assert status == GoalStatus.STATUS_SUCCEEDED, result.error_msg


def until(condition, timeout_s=TIMEOUT_S, poll_s=0.005) -> bool:
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(poll_s)
    return True


def test_a_newer_goal_supersedes_one_still_waiting(nav2_planner):
    """Nav2 replans by sending a newer goal: the one waiting behind the plan in progress aborts,
    the plan in progress and the newest are served."""
    node, _, to_pose, _ = nav2_planner
    set_samples(node, SLOW_SAMPLES)
    try:
        # each goal sent once the one before is where this test wants it: the first planning, the
        # second waiting behind it (however the executor schedules their callbacks)
        handles = [wait(to_pose.send_goal_async(to_pose_goal()))]
        assert until(lambda: node.worker.planning(COMPUTE_PATH_TO_POSE))
        handles.append(wait(to_pose.send_goal_async(to_pose_goal())))
        assert until(lambda: node.worker.waiting(COMPUTE_PATH_TO_POSE))
        handles.append(wait(to_pose.send_goal_async(to_pose_goal())))
    finally:
        set_samples(node, 0)   # read when each plan starts
    answers = [wait(h.get_result_async()) for h in handles]
    assert [a.status for a in answers] == [GoalStatus.STATUS_SUCCEEDED, GoalStatus.STATUS_ABORTED,
                                           GoalStatus.STATUS_SUCCEEDED], [a.result.error_msg for a in answers]
    assert answers[1].result.error_code == ComputePathToPose.Result.UNKNOWN
    assert "superseded" in answers[1].result.error_msg


def test_each_result_of_ours_is_the_code_of_its_nav2_name_in_each_action():
    from rgg_ros.interface.nav2_messages import NAV2_NAME_OF, nav2_code
    from rgg_ros.interface.topics import RESULT_CODES

    for result_type, unknown in ((ComputePathToPose.Result, 200), (ComputePathThroughPoses.Result, 300)):
        for name, code in RESULT_CODES.items():
            expected = getattr(result_type, name if hasattr(result_type, name) else NAV2_NAME_OF[name])
            assert nav2_code(result_type, code) == expected, name
        assert nav2_code(result_type, 999) == unknown
    # plan_result's own numbers are ComputePathThroughPoses' where Nav2 names the result
    for name, code in RESULT_CODES.items():
        if hasattr(ComputePathThroughPoses.Result, name):
            assert getattr(ComputePathThroughPoses.Result, name) == code, name
