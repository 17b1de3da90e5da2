"""What ROS adds to a plan: GetPlan round trips and goal_pose -> plan latency of a planner_node
in its own process, beside the planner's own latency for the same plans (from its /diagnostics).

Requests go to random open-cell start/goal pairs (seeded); each path is measured ``repeats``
times after ``warmup`` unmeasured requests.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path as PathMsg
from nav_msgs.srv import GetPlan
from rclpy.node import Node

from rgg_ros.domains import domain_for
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
from rgg_ros.interface.qos import qos_profile
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import call_service, wait_for_subscribers, wait_until_active
from rgg_ros.interface.messages import goal_msg, odometry_msg

BENCH_DOMAIN_ID = 78
STARTUP_TIMEOUT_S = 180.0
REQUEST_TIMEOUT_S = 60.0
PERCENTILE = 95
ODOM_PERIOD_S = 0.01     # 100 Hz


@dataclass
class Timings:
    round_trip_ms: list[float] = field(default_factory=list)   # client: request sent to plan received
    planner_ms: list[float] = field(default_factory=list)      # the planner's own time (node's diagnostics)
    node_ms: list[float] = field(default_factory=list)         # node: request received to plan published

    @staticmethod
    def stats(values: list[float]) -> tuple[float, float]:
        return float(np.median(values)), float(np.percentile(values, PERCENTILE))


@dataclass
class NodeBenchResult:
    service: Timings
    goal: Timings
    startup_s: float


class BenchClient(Node):
    """Calls get_plan, publishes odom + goal_pose, and listens to plan and /diagnostics."""

    def __init__(self, **kwargs):
        super().__init__("node_bench_client", **kwargs)
        self.client = self.create_client(GetPlan, itf.GET_PLAN_SERVICE)
        self.odom_pub = self.create_publisher(Odometry, itf.ODOM.name, qos_profile(itf.ODOM))
        self.goal_pub = self.create_publisher(PoseStamped, itf.GOAL_POSE.name, qos_profile(itf.GOAL_POSE))
        self._cond = threading.Condition()
        # Odometry goes out every ODOM_PERIOD_S, as from a robot: the planner reads it best-effort,
        # so one message alone may be lost.
        self.odometry: Odometry | None = None
        self.create_timer(ODOM_PERIOD_S, self._publish_odometry)
        self._plans: dict[int, float] = {}          # plan stamp -> perf_counter at receipt
        self._latencies: dict[str, list[tuple[float, float]]] = {"get_plan": [], "goal_pose": []}
        # Raw: the benchmark measures the node and the transport, not this client deserializing
        # every 381-pose Path in Python; the stamp is all it needs.
        self.create_subscription(PathMsg, itf.PLAN.name, self._on_plan, qos_profile(itf.PLAN), raw=True)
        self.create_subscription(DiagnosticArray, itf.DIAGNOSTICS.name, self._on_diagnostics,
                                 qos_profile(itf.DIAGNOSTICS))

    def _publish_odometry(self) -> None:
        if self.odometry is not None:
            self.odom_pub.publish(self.odometry)

    def _on_plan(self, raw: bytes) -> None:
        received = time.perf_counter()
        with self._cond:
            self._plans[cv.cdr_header_stamp_ns(raw)] = received
            self._cond.notify_all()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        with self._cond:
            for s in msg.status:
                values = cv.status_values(s)
                if s.name == itf.PLAN_STATUS_NAME and itf.PlanKeys.LATENCY_MS in values:
                    self._latencies[values[itf.PlanKeys.SOURCE]].append(
                        (float(values[itf.PlanKeys.LATENCY_MS]), float(values[itf.PlanKeys.REQUEST_LATENCY_MS])))
            self._cond.notify_all()

    def planner_latency(self, source: str, index: int, timeout_s: float) -> tuple[float, float]:
        """(the planner's own ms, the node's receipt-to-publication ms) of the index-th plan from
        ``source`` (waits for its status)."""
        with self._cond:
            if not self._cond.wait_for(lambda: len(self._latencies[source]) > index, timeout_s):
                raise TimeoutError(f"no diagnostics for {source} plan {index}")
            return self._latencies[source][index]

    def wait_plan(self, stamp_ns: int, timeout_s: float) -> float:
        with self._cond:
            if not self._cond.wait_for(lambda: stamp_ns in self._plans, timeout_s):
                raise TimeoutError("no plan on the plan topic")
            return self._plans[stamp_ns]


def request_pairs(env: str, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Starts and goals of the domain's own episodes with random goals (Multi2D in Maze2D)."""
    tasks = domain_for(env).episode_tasks(seed, n, multi_task=True)
    return [(np.asarray(t.start, dtype=np.float64), np.asarray(t.goal, dtype=np.float64)[:2]) for t in tasks]


def bench_node(env: str, planner_params: dict, repeats: int, warmup: int, domain_id: int, log_dir: Path,
               seed: int = 0, say=print) -> NodeBenchResult:
    frame = "map"
    pairs = request_pairs(env, warmup + repeats, seed)
    node = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, planner_params, domain_id,
                       Path(log_dir) / f"{itf.PLANNER_NODE_NAME}.log")
    with spinning_context(domain_id) as ros, node:
        client = ros.add(BenchClient(context=ros.context))
        t0 = time.monotonic()
        if not wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_TIMEOUT_S, alive=lambda: node.running):
            raise RuntimeError(f"planner_node did not become active; its log ends:\n{node.log_tail()}")
        startup = time.monotonic() - t0
        if not client.client.wait_for_service(timeout_sec=STARTUP_TIMEOUT_S):
            raise RuntimeError("get_plan did not appear")
        say(f"planner_node active after {startup:.1f} s; {warmup} warm-up + {repeats} requests per path")
        service, goal = Timings(), Timings()
        for i, (start, goal_xy) in enumerate(pairs):
            stamp = client.get_clock().now().nanoseconds
            request = GetPlan.Request(start=goal_msg(start[:2], stamp, frame), goal=goal_msg(goal_xy, stamp, frame))
            t = time.perf_counter()
            response = call_service(client.client, request, REQUEST_TIMEOUT_S)
            rt = 1e3 * (time.perf_counter() - t)
            if response is None or not response.plan.poses:
                raise RuntimeError(f"get_plan request {i} got no plan")
            own, in_node = client.planner_latency("get_plan", i, REQUEST_TIMEOUT_S)
            if i >= warmup:
                service.round_trip_ms.append(rt)
                service.planner_ms.append(own)
                service.node_ms.append(in_node)
        # The planner reads goals and states volatile: nothing published before they matched arrives.
        for pub in (client.odom_pub, client.goal_pub):
            if not wait_for_subscribers(pub, timeout_s=STARTUP_TIMEOUT_S):
                raise RuntimeError(f"planner_node did not subscribe to {pub.topic_name}")
        for i, (start, goal_xy) in enumerate(pairs):
            stamp = client.get_clock().now().nanoseconds
            t = time.perf_counter()
            client.odometry = odometry_msg(start, stamp, frame, "base_link")
            client.odom_pub.publish(client.odometry)
            client.goal_pub.publish(goal_msg(goal_xy, stamp, frame))
            received = client.wait_plan(stamp, REQUEST_TIMEOUT_S)
            own, in_node = client.planner_latency("goal_pose", i, REQUEST_TIMEOUT_S)
            if i >= warmup:
                goal.round_trip_ms.append(1e3 * (received - t))
                goal.planner_ms.append(own)
                goal.node_ms.append(in_node)
    return NodeBenchResult(service, goal, startup)
