"""planner_node talks to standard ROS clients: publishers and subscribers with default QoS
(``qos_profile=10``: reliable, volatile), as RViz, ``ros2 topic pub`` and robot drivers use."""
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path

from rgg_ros.interface import messages as cv
from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import goal_msg, odometry_msg

DEFAULT_QOS_DOMAIN = 177
FAST = {"sampler": "ddim", "n_steps": 2}
START, GOAL = (-1.0, -1.0), (1.0, 1.0)
DEFAULT_DEPTH = 10     # what `create_publisher(type, topic, 10)` asks for
REPUBLISH_S = 0.2
MATCH_TIMEOUT_S = 20.0


def test_default_qos_publishers_of_odom_and_goal_pose_get_a_plan(planner_in_process, tiny_bundle):
    import threading

    with planner_in_process(DEFAULT_QOS_DOMAIN, bundle=str(tiny_bundle), **FAST) as (ros, node, client):
        plans, got = [], threading.Event()
        client.create_subscription(Path, itf.PLAN.name, lambda m: (plans.append(m), got.set()), DEFAULT_DEPTH)
        odom_pub = client.create_publisher(Odometry, itf.ODOM.name, DEFAULT_DEPTH)
        goal_pub = client.create_publisher(PoseStamped, itf.GOAL_POSE.name, DEFAULT_DEPTH)
        for pub in (odom_pub, goal_pub):   # an incompatible QoS is never matched
            assert wait_for_subscribers(pub, timeout_s=MATCH_TIMEOUT_S), f"{pub.topic_name}: no subscription matched"
        stamp = client.get_clock().now().nanoseconds
        goal_pub.publish(goal_msg(GOAL, stamp, "map"))
        # A robot publishes odometry all the time: keep doing so until the plan arrives.
        for _ in range(int(MATCH_TIMEOUT_S / REPUBLISH_S)):
            odom_pub.publish(odometry_msg([*START, 0.0, 0.0], stamp, "map", "base_link"))
            if got.wait(REPUBLISH_S):
                break
        assert plans, "no plan for a default-QoS goal"
        assert cv.stamp_to_ns(plans[-1].header.stamp) == stamp and len(plans[-1].poses) > 1


def test_get_parameters_says_what_the_configured_planner_runs(tmp_path):
    """``bundle:=hopper-medium`` alone serves the domain's planner (value-guided diffuser, DDIM-5):
    a standard parameter client reads exactly that, not the declared Maze2D defaults; a parameter
    someone gave stays theirs."""
    from rcl_interfaces.srv import GetParameters
    from rclpy import create_node

    from rgg_ros.domains import domain_for
    from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
    from rgg_ros.harness.ros_context import spinning_context
    from rgg_ros.harness.ros_waits import call_service, wait_until_active

    domain_id, names = 189, ["method", "sampler", "n_steps", "alpha", "n_samples"]
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, {"bundle": "hopper-medium", "seed": 3}, domain_id,
                          tmp_path / "planner_node.log")
    with spinning_context(domain_id) as ros, planner:
        client = ros.add(create_node("parameter_client", context=ros.context))
        assert wait_until_active(client, itf.PLANNER_NODE_NAME, 120.0, alive=lambda: planner.running), planner.log_tail()
        get = client.create_client(GetParameters, f"/{itf.PLANNER_NODE_NAME}/get_parameters")
        assert get.wait_for_service(timeout_sec=MATCH_TIMEOUT_S)
        reply = call_service(get, GetParameters.Request(names=names + ["seed"]), MATCH_TIMEOUT_S)
    values = [v.string_value or v.integer_value or v.double_value for v in reply.values]
    served = domain_for("hopper-medium").planner_defaults()
    assert values[:5] == [served.method, served.sampler.sampler, served.sampler.n_steps, served.guidance.alpha,
                          served.selection.n_samples], (values, planner.log_tail())
    assert values[5] == 3
    assert "method diffuser" in planner.log_tail()
