"""``rgg bench soak``'s client node: sends one valid request at a time to a planner_node in another
process and collects, by stamp, every result on ``plan_result`` and every plan it published, so
the soak can count each request's results and check each plan.

Maze2D requests go as GetPlan calls (start and goal poses) or as odometry + ``goal_pose``; a
closed-loop task's as labelled states on ``observation``. Each request carries a stamp of its own,
which the node copies into its result (``goal_stamp``) and onto its plan's header.
"""
from __future__ import annotations

import threading
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path as PathMsg
from nav_msgs.srv import GetPlan
from rclpy.node import Node
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import JointTrajectory

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile

FRAME = "map"
ODOM_PERIOD_S = 0.01       # odometry goes out at 100 Hz while goal_pose requests run, as from a robot
ODOM_SETTLE_S = 0.03       # a new start is on the wire this long before its goal (the planner reads the newest)
REQUEST_KINDS = ("get_plan", "goal_pose", "observation")


@dataclass(frozen=True)
class SoakRequest:
    """One valid request: Maze2D ``start`` (x, y, vx, vy) and ``goal`` (x, y); a closed-loop task's
    ``start`` is the whole state and ``goal`` its goal order (None where the task has none)."""

    start: np.ndarray
    goal: np.ndarray | None


@dataclass
class Received:
    """What came back for one stamp: its results (more than one is a fault) and its plan."""

    results: list[DiagnosticStatus]
    first_result_at: float | None = None    # perf_counter at the first result
    plan: object | None = None              # Path (Maze2D) or JointTrajectory (closed loop)


class SoakClient(Node):
    def __init__(self, request_kind: str, observation_names: tuple[str, ...] = (), **kwargs):
        if request_kind not in REQUEST_KINDS:
            raise ValueError(f"request kind {request_kind!r}: expected one of {', '.join(REQUEST_KINDS)}")
        super().__init__("soak_client", **kwargs)
        self.request_kind = request_kind
        self.names = tuple(observation_names)
        self._cond = threading.Condition()
        self._received: dict[int, Received] = {}
        self._stamp = 0
        self.unmatched_results = 0      # results for stamps this client never sent
        self.create_subscription(DiagnosticStatus, itf.PLAN_RESULT.name, self._on_result, qos_profile(itf.PLAN_RESULT))
        self.odometry: Odometry | None = None
        if request_kind == "observation":
            self.publisher = self.create_publisher(Float32MultiArray, itf.OBSERVATION.name, 10)
            self.create_subscription(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, self._on_plan,
                                     qos_profile(itf.PLAN_JOINT_TRAJECTORY))
        else:
            self.get_plan = self.create_client(GetPlan, itf.GET_PLAN_SERVICE)
            self.publisher = self.create_publisher(PoseStamped, itf.GOAL_POSE.name, qos_profile(itf.GOAL_POSE))
            self.odom_pub = self.create_publisher(Odometry, itf.ODOM.name, qos_profile(itf.ODOM))
            self.create_timer(ODOM_PERIOD_S, self._publish_odometry)
            self.create_subscription(PathMsg, itf.PLAN.name, self._on_plan, qos_profile(itf.PLAN))

    # ------------------------------------------------------------------ callbacks
    def _publish_odometry(self) -> None:
        if self.odometry is not None:
            self.odom_pub.publish(self.odometry)

    def _on_result(self, status: DiagnosticStatus) -> None:
        stamp = int(cv.status_values(status).get(itf.PlanKeys.GOAL_STAMP, -1))
        now = time.perf_counter()
        with self._cond:
            got = self._received.get(stamp)
            if got is None:
                self.unmatched_results += 1
            else:
                got.results.append(status)
                got.first_result_at = got.first_result_at or now
            self._cond.notify_all()

    def _on_plan(self, msg) -> None:
        with self._cond:
            got = self._received.get(cv.stamp_to_ns(msg.header.stamp))
            if got is not None:
                got.plan = msg
            self._cond.notify_all()

    # ------------------------------------------------------------------ requests
    def fresh_stamp(self) -> int:
        self._stamp += 1   # unique even when the clock has not moved since the last one
        return self.get_clock().now().nanoseconds + self._stamp

    def send(self, request: SoakRequest) -> tuple[int, float, object | None]:
        """Sends ``request``; returns (its stamp, perf_counter when sent, the GetPlan future or None)."""
        stamp = self.fresh_stamp()
        with self._cond:
            self._received[stamp] = Received([])
        if self.request_kind == "observation":
            msg = lm.observation_msg(request.start, self.names, stamp, step=0, goal=request.goal)
            sent = time.perf_counter()
            self.publisher.publish(msg)
            return stamp, sent, None
        start_xy, goal_xy = request.start[:2], request.goal[:2]
        if self.request_kind == "get_plan":
            call = GetPlan.Request(start=cv.goal_msg(start_xy, stamp, FRAME), goal=cv.goal_msg(goal_xy, stamp, FRAME))
            sent = time.perf_counter()
            return stamp, sent, self.get_plan.call_async(call)
        self.odometry = cv.odometry_msg(request.start, stamp, FRAME, "base_link")
        self.odom_pub.publish(self.odometry)
        time.sleep(ODOM_SETTLE_S)
        sent = time.perf_counter()
        self.publisher.publish(cv.goal_msg(goal_xy, stamp, FRAME))
        return stamp, sent, None

    def wait(self, stamp: int, timeout_s: float, alive, want_plan: bool) -> Received:
        """Until the stamp's first result (and, when ``want_plan``, its plan) came, ``alive()`` turned
        False or ``timeout_s`` passed; returns what came so far."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                got = self._received[stamp]
                if got.results and (got.plan is not None or not want_plan):
                    return got
                left = deadline - time.monotonic()
                if left <= 0 or not alive():
                    return got
                self._cond.wait(min(left, 0.5))

    @staticmethod
    def response(future, timeout_s: float, alive) -> object | None:
        """A GetPlan call's response, or None when it did not come in time or ``alive()`` turned False."""
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        deadline = time.monotonic() + timeout_s
        while not done.wait(0.5):
            if time.monotonic() > deadline or not alive():
                future.cancel()
                return None
        return future.result()

    def result_counts(self) -> Counter:
        """Results received per stamp sent."""
        with self._cond:
            return Counter({stamp: len(got.results) for stamp, got in self._received.items()})

    def forget_plan(self, stamp: int) -> None:
        """Drops a checked plan (2,000 of them would be the client's memory, not the node's)."""
        with self._cond:
            self._received[stamp].plan = None
