"""``rgg bench fuzz``'s Maze2D client and fuzzer, and what every fuzzer shares (config, report,
verdicts; the entry point is ``fuzz_run``): seeded bad-but-legal inputs against planner_node and sim_bridge_node, each
in its own process on one ROS domain, discovery kept on this machine.

A client node with default QoS (as any peer on the domain has) sends the cases of ``fuzz_cases``
one after another and judges each answer: a case is *answered* when the node responded (a
response, a coded result on ``plan_result``, a status on ``/diagnostics``); a *silent wrong plan*
is a published plan with non-finite poses or a start other than the one requested, an OK plan or
an accepted parameter or transition for an input that must be refused; a *crash* is a node
process that died, a *stall* a simulator that stopped stepping. The nodes' resident memory comes
from /proc/<pid>/status at the start (after a warm-up plan), every REPORT_EVERY cases and at the end.
"""
from __future__ import annotations

import math
import os
import threading
import time
from collections import OrderedDict
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.msg import Odometry, Path as PathMsg
from nav_msgs.srv import GetPlan
from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float32MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from rgg_ros.fuzz.cases import LABELS, SHUTDOWN, TRANSITIONS, Case
from rgg_ros.harness.launcher import NodeProcess
from rgg_ros.harness.proc_status import rss_mb
from rgg_ros.harness.ros_waits import call_service
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile
from rgg_ros.domains import PlanningInputError, domain_for

FUZZ_DOMAIN_ID = 79            # the demo uses 77, `rgg bench node` 78
REPORT_EVERY = 100             # cases between memory samples
# A node's resident memory may grow this much from the first sample (after a warm-up plan) to
# the last: the lifecycle cases configure the planner again several times, and torch keeps some
# allocator caches; a leak per request (hundreds of them) goes past it.
RSS_GROWTH_BOUND_MB = 150.0
STARTUP_TIMEOUT_S = 180.0
PLAN_TIMEOUT_S = 90.0          # planner_node answers a GetPlan within 60 s; room for a loaded machine
QUICK_TIMEOUT_S = 15.0         # a parameter set, a refused transition, a simulator's status
CONFIGURE_TIMEOUT_S = 120.0    # configure loads the bundle
START_TOLERANCE = 1e-3         # a plan's first pose is its start (the model is conditioned on it)
ODOM_PERIOD_S = 0.02           # the client's odometry, as a robot's, while no odom case runs
BAD_STATE_REPEATS = 3          # a bad state is sent this often (the planner reads states best-effort)
BAD_STATE_SETTLE_S = 0.05
KNOWN_STARTS = 20_000          # stamps of starts sent, to check the start of every plan on the topic
SIM_RATE_HZ = 20.0             # the simulators step slowly: they only have to keep stepping
SIM_NAMESPACES = {"plan_trajectory": "/fuzz_trajectory_sim", "plan": "/fuzz_path_sim"}
FAR_STAMP_S = 10**9            # simulator plans start from stamps no episode published


@dataclass
class FuzzConfig:
    bundle: str = "maze2d-large"
    env: str = "maze2d-large"
    method: str | None = None
    sampler: str | None = "ddim"   # None: the bundle's domain default (closed-loop domains)
    n_steps: int | None = 8
    cases: int = 400
    seed: int = 0
    domain_id: int = FUZZ_DOMAIN_ID
    out_dir: Path = Path("out/bench-fuzz")
    max_seconds: float = 1800.0
    simulator: bool = True
    rss_growth_bound_mb: float = RSS_GROWTH_BOUND_MB
    device: str = "cpu"            # planner_node's device parameter


@dataclass
class Tally:
    cases: int = 0
    answered: int = 0
    refused: int = 0          # answered with a refusal (an error code, success=False, ERROR)
    wrong: int = 0
    skipped: int = 0          # not sent: its node had died, or the time was up


@dataclass
class FuzzReport:
    tallies: dict[str, Tally]
    crashes: list[str] = field(default_factory=list)
    stalls: list[str] = field(default_factory=list)
    wrong: list[str] = field(default_factory=list)
    unanswered: list[str] = field(default_factory=list)
    rss_mb: list[tuple[str, dict[str, float]]] = field(default_factory=list)
    rss_growth_bound_mb: float = RSS_GROWTH_BOUND_MB
    seconds: float = 0.0
    reasons: dict[str, str] = field(default_factory=dict)   # a refusal's reason per case kind (closed loop)

    def total(self) -> Tally:
        t = Tally()
        for v in self.tallies.values():
            for k in asdict(t):
                setattr(t, k, getattr(t, k) + getattr(v, k))
        return t

    def rss_growth(self) -> dict[str, float]:
        if len(self.rss_mb) < 2:
            return {}
        first, last = self.rss_mb[0][1], self.rss_mb[-1][1]
        return {name: last[name] - first[name] for name in first if name in last}

    @property
    def ok(self) -> bool:
        grown = any(g > self.rss_growth_bound_mb for g in self.rss_growth().values())
        return not (self.crashes or self.stalls or self.wrong or self.unanswered or grown)

    def to_dict(self) -> dict:
        return {"ok": self.ok, "total": asdict(self.total()), "tallies": {k: asdict(v) for k, v in self.tallies.items()},
                "crashes": self.crashes, "stalls": self.stalls, "wrong": self.wrong, "unanswered": self.unanswered,
                "rss_mb": self.rss_mb, "rss_growth_mb": self.rss_growth(),
                "rss_growth_bound_mb": self.rss_growth_bound_mb, "seconds": self.seconds,
                **({"reasons": self.reasons} if self.reasons else {})}


def stamp_ns(stamp: tuple[int, int]) -> int:
    return int(stamp[0]) * cv.NS_PER_S + int(stamp[1])


def _header(frame: str, stamp: tuple[int, int]):
    h = cv.header(frame, 0)
    h.stamp.sec, h.stamp.nanosec = int(stamp[0]), int(stamp[1])
    return h


def _pose(xy, frame: str, stamp: tuple[int, int]) -> PoseStamped:
    msg = PoseStamped(header=_header(frame, stamp))
    msg.pose.position.x, msg.pose.position.y = float(xy[0]), float(xy[1])
    msg.pose.orientation.w = 1.0
    return msg


def _parse_vector(text: str) -> np.ndarray:
    """A vector as the planner's results print it: "[1.0000, nan, ...]"."""
    inner = text.strip()[1:-1]
    return np.array([float(v) for v in inner.split(",")] if inner.strip() else [], dtype=np.float64)


def parameter_msg(name: str, value, ros_type: str) -> ParameterMsg:
    kinds = {"bool": (ParameterType.PARAMETER_BOOL, "bool_value"),
             "integer": (ParameterType.PARAMETER_INTEGER, "integer_value"),
             "double": (ParameterType.PARAMETER_DOUBLE, "double_value"),
             "string": (ParameterType.PARAMETER_STRING, "string_value"),
             "integer_array": (ParameterType.PARAMETER_INTEGER_ARRAY, "integer_array_value"),
             "byte_array": (ParameterType.PARAMETER_BYTE_ARRAY, "byte_array_value")}
    if ros_type == "not_set":
        return ParameterMsg(name=name, value=ParameterValue(type=ParameterType.PARAMETER_NOT_SET))
    kind, slot = kinds[ros_type]
    if ros_type == "byte_array":
        value = [bytes([b]) for b in value]
    return ParameterMsg(name=name, value=ParameterValue(type=kind, **{slot: value}))


class FuzzClient(Node):
    """Sends the cases and collects what comes back: results, plans, statuses, simulator odometry."""

    def __init__(self, env: str, simulators: list[str], **kwargs):
        super().__init__("fuzz_client", **kwargs)
        self.domain = domain_for(env)
        self.home = tuple(float(v) for v in self.domain.episode_tasks(0, 1, multi_task=True)[0].start[:2])
        self._cond = threading.Condition()
        planner = f"/{itf.PLANNER_NODE_NAME}"
        # Inputs with default QoS, as any peer has.
        self.goal_pub = self.create_publisher(PoseStamped, itf.GOAL_POSE.name, 10)
        self.odom_pub = self.create_publisher(Odometry, itf.ODOM.name, 10)
        self.obs_pub = self.create_publisher(Float32MultiArray, itf.OBSERVATION.name, 10)
        self.get_plan = self.create_client(GetPlan, itf.GET_PLAN_SERVICE, qos_profile=QoSProfile(depth=100))
        self.set_parameters = self.create_client(SetParameters, f"{planner}/set_parameters")
        self.get_parameters = self.create_client(GetParameters, f"{planner}/get_parameters")
        self.change_state = self.create_client(ChangeState, f"{planner}/change_state")
        self.get_state = self.create_client(GetState, f"{planner}/get_state")
        self.plan_pubs = {
            "plan_trajectory": self.create_publisher(MultiDOFJointTrajectory,
                                                     f"{SIM_NAMESPACES['plan_trajectory']}/{itf.PLAN_TRAJECTORY.name}", 10),
            "plan": self.create_publisher(PathMsg, f"{SIM_NAMESPACES['plan']}/{itf.PLAN.name}", 10)}
        self.results: dict[int, DiagnosticStatus] = {}
        self.follow_statuses: dict[int, DiagnosticStatus] = {}
        self.plan_problems: list[str] = []
        self.plans_seen = 0
        self.known_starts: OrderedDict[int, tuple[float, float]] = OrderedDict()
        self.sim_odom = {name: 0 for name in simulators}
        self.create_subscription(DiagnosticStatus, itf.PLAN_RESULT.name, self._on_result, qos_profile(itf.PLAN_RESULT))
        self.create_subscription(PathMsg, itf.PLAN.name, self._on_plan, qos_profile(itf.PLAN))
        self.create_subscription(DiagnosticArray, itf.DIAGNOSTICS.name, self._on_diagnostics, 100)
        for name in simulators:
            self.create_subscription(Odometry, f"{SIM_NAMESPACES[name]}/{itf.ODOM.name}",
                                     lambda _, n=name: self._count_odom(n), qos_profile(itf.ODOM))
        self.streaming = True
        self.create_timer(ODOM_PERIOD_S, self._stream_odometry)

    # ------------------------------------------------------------------ callbacks
    def _on_result(self, status) -> None:
        values = cv.status_values(status)
        with self._cond:
            self.results[int(values.get(itf.PlanKeys.GOAL_STAMP, -1))] = status
            self._cond.notify_all()

    def _on_diagnostics(self, msg) -> None:
        with self._cond:
            for s in msg.status:
                if s.name == itf.FOLLOW_STATUS_NAME:
                    self.follow_statuses[int(cv.status_values(s)[itf.FollowKeys.PLAN_STAMP])] = s
            self._cond.notify_all()

    def _count_odom(self, name: str) -> None:
        with self._cond:
            self.sim_odom[name] += 1

    def _on_plan(self, path) -> None:
        """Every plan the planner publishes: finite, starting in the map, where it was asked to."""
        if not path.poses:
            return
        xy = cv.path_xy(path)
        problem = None
        if not np.isfinite(xy).all():
            problem = "a pose is NaN or inf"
        elif (where := _position_problem(self.domain, xy[0])) is not None:
            problem = f"its first pose: {where}"
        else:
            with self._cond:
                start = self.known_starts.get(cv.stamp_to_ns(path.header.stamp))
            if start is not None and np.max(np.abs(xy[0] - start)) > START_TOLERANCE:
                problem = f"it starts at {xy[0].round(4).tolist()}, its start state was {np.round(start, 4).tolist()}"
        with self._cond:
            self.plans_seen += 1
            if problem:
                self.plan_problems.append(f"plan on '{itf.PLAN.name}' stamped {cv.stamp_to_ns(path.header.stamp)}: {problem}")

    def _stream_odometry(self) -> None:
        if self.streaming:
            self.publish_state((*self.home, 0.0, 0.0), "map", None)

    # ------------------------------------------------------------------ sending
    def remember_start(self, stamp: int, xy) -> None:
        with self._cond:
            self.known_starts[int(stamp)] = (float(xy[0]), float(xy[1]))
            while len(self.known_starts) > KNOWN_STARTS:
                self.known_starts.popitem(last=False)

    def now_stamp(self) -> tuple[int, int]:
        return divmod(self.get_clock().now().nanoseconds, cv.NS_PER_S)

    def publish_state(self, state, frame: str, stamp: tuple[int, int] | None) -> int:
        stamp = stamp or self.now_stamp()
        msg = Odometry(header=_header(frame, stamp), child_frame_id="base_link")
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        p.x, p.y, v.x, v.y = (float(s) for s in state)
        msg.pose.pose.orientation.w = 1.0
        self.remember_start(stamp_ns(stamp), state[:2])
        self.odom_pub.publish(msg)
        return stamp_ns(stamp)

    def wait_result(self, key: int, timeout_s: float) -> DiagnosticStatus | None:
        with self._cond:
            self._cond.wait_for(lambda: key in self.results, timeout_s)
            return self.results.pop(key, None)

    def wait_follow_status(self, key: int, timeout_s: float) -> DiagnosticStatus | None:
        with self._cond:
            self._cond.wait_for(lambda: key in self.follow_statuses, timeout_s)
            return self.follow_statuses.pop(key, None)

    def state(self) -> str | None:
        response = call_service(self.get_state, GetState.Request(), QUICK_TIMEOUT_S)
        return None if response is None else response.current_state.label


def _position_problem(domain, xy) -> str | None:
    """Why ``xy`` is no place a plan may start (outside the map, in a wall), from the domain's checks."""
    try:
        domain.check_goal(xy)
    except PlanningInputError as e:
        return str(e)
    return None


@dataclass
class Verdict:
    answered: bool
    refused: bool = False
    wrong: str | None = None      # why the answer is wrong


class Fuzzer:
    """Runs the cases against the nodes through a FuzzClient; one ``run_<kind>`` per case kind."""

    def __init__(self, client: FuzzClient, planner: NodeProcess, simulators: dict[str, NodeProcess]):
        self.client, self.planner, self.simulators = client, planner, simulators
        self.originals: dict[str, ParameterValue] = {}

    # ------------------------------------------------------------------ planner: topics
    def run_goal_pose(self, case: Case) -> Verdict:
        stamp = case.data["stamp"] or self.client.now_stamp()
        self.client.goal_pub.publish(_pose(case.data["goal"], case.data["frame"], stamp))
        return self._judge_goal(case, stamp_ns(stamp))

    def _judge_goal(self, case: Case, key: int, bad_start=None) -> Verdict:
        status = self.client.wait_result(key, PLAN_TIMEOUT_S)
        if status is None:
            return Verdict(False)
        values = cv.status_values(status)
        if int(values[itf.PlanKeys.CODE]) != itf.PlanResultCode.NONE:
            return Verdict(True, refused=True)
        if bad_start is None:
            return Verdict(True, wrong="planned, but must be refused" if case.should_refuse else None)
        # A state case: wrong only if the plan was made from the bad state (a best-effort state
        # may be lost; then the goal is planned from the client's last good one, rightly).
        start = _parse_vector(values.get(itf.PlanKeys.START, "[]"))
        bad = np.asarray(bad_start, dtype=np.float64)
        same = start.shape == bad.shape and np.allclose(start, bad, rtol=1e-4, atol=1e-3, equal_nan=True)
        return Verdict(True, wrong=f"planned from the bad state {values.get(itf.PlanKeys.START)}" if same else None)

    def _bad_state(self, case: Case, send: Callable[[tuple[int, int]], None], bad_start) -> Verdict:
        """Stop the good odometry, send the bad state, then a valid goal no newer than it."""
        self.client.streaming = False
        try:
            time.sleep(2 * ODOM_PERIOD_S)
            stamp = self.client.now_stamp()
            for _ in range(BAD_STATE_REPEATS):
                send(stamp)
            time.sleep(BAD_STATE_SETTLE_S)
            self.client.goal_pub.publish(_pose(case.data["goal"], "map", stamp))
            return self._judge_goal(case, stamp_ns(stamp), bad_start)
        finally:
            self.client.streaming = True

    def run_odom(self, case: Case) -> Verdict:
        state = case.data["state"]
        return self._bad_state(case, lambda stamp: self.client.publish_state(state, case.data["frame"], stamp), state)

    def run_observation(self, case: Case) -> Verdict:
        msg = Float32MultiArray(data=[float(v) for v in case.data["values"]])
        # Float32: what the planner receives is the float32 rounding of the values.
        sent = np.asarray(case.data["values"], dtype=np.float32).astype(np.float64)
        return self._bad_state(case, lambda stamp: self.client.obs_pub.publish(msg), sent)

    # ------------------------------------------------------------------ planner: get_plan
    def _request(self, call: dict) -> GetPlan.Request:
        start_stamp = call["start_stamp"] or self.client.now_stamp()
        if stamp_ns(start_stamp):
            self.client.remember_start(stamp_ns(start_stamp), call["start"])
        return GetPlan.Request(start=_pose(call["start"], call["start_frame"], start_stamp),
                               goal=_pose(call["goal"], call["goal_frame"], call["goal_stamp"] or self.client.now_stamp()))

    def _judge_response(self, response, request: GetPlan.Request, should_refuse: bool) -> Verdict:
        if response is None:
            return Verdict(False)
        if not response.plan.poses:
            return Verdict(True, refused=True)
        if should_refuse:
            return Verdict(True, wrong="a plan, but the request must be refused")
        xy = cv.path_xy(response.plan)
        start = cv.pose_xy(request.start)
        if not np.isfinite(xy).all():
            return Verdict(True, wrong="the plan has NaN or inf poses")
        if np.max(np.abs(xy[0] - start)) > START_TOLERANCE:
            return Verdict(True, wrong=f"the plan starts at {xy[0].round(4).tolist()}, not at {start.round(4).tolist()}")
        return Verdict(True)

    def run_get_plan(self, case: Case) -> Verdict:
        request = self._request(case.data)
        return self._judge_response(call_service(self.client.get_plan, request, PLAN_TIMEOUT_S), request,
                                    case.should_refuse)

    def run_burst(self, case: Case) -> Verdict:
        requests = [self._request(c) for c in case.data["calls"]]
        done = threading.Semaphore(0)
        futures = [self.client.get_plan.call_async(r) for r in requests]
        for f in futures:
            f.add_done_callback(lambda _: done.release())
        deadline = time.monotonic() + PLAN_TIMEOUT_S
        for _ in futures:
            if not done.acquire(timeout=max(0.0, deadline - time.monotonic())):
                break
        verdicts = [self._judge_response(f.result() if f.done() else None, r, refuse)
                    for f, r, refuse in zip(futures, requests, case.data["refuse"])]
        wrong = "; ".join(f"call {i}: {v.wrong}" for i, v in enumerate(verdicts) if v.wrong)
        return Verdict(all(v.answered for v in verdicts), refused=all(v.refused for v in verdicts), wrong=wrong or None)

    # ------------------------------------------------------------------ planner: parameters
    def read_originals(self, names) -> None:
        response = call_service(self.client.get_parameters, GetParameters.Request(names=list(names)), QUICK_TIMEOUT_S)
        if response is not None:
            self.originals = dict(zip(names, response.values))

    def run_parameter(self, case: Case) -> Verdict:
        name = case.data["name"]
        request = SetParameters.Request(parameters=[parameter_msg(name, case.data["value"], case.data["type"])])
        response = call_service(self.client.set_parameters, request, QUICK_TIMEOUT_S)
        if response is None:
            return Verdict(False)
        result = response.results[0]
        if not result.successful:
            return Verdict(True, refused=True)
        if name in self.originals:   # a legal value: put the old one back before the next case
            call_service(self.client.set_parameters, SetParameters.Request(
                parameters=[ParameterMsg(name=name, value=self.originals[name])]), QUICK_TIMEOUT_S)
        return Verdict(True, wrong="accepted, but must be refused" if case.should_refuse else None)

    # ------------------------------------------------------------------ planner: lifecycle
    def _transition(self, tid: int, label: str = "", timeout_s: float = CONFIGURE_TIMEOUT_S):
        request = ChangeState.Request(transition=Transition(id=tid, label=label))
        return call_service(self.client.change_state, request, timeout_s)

    def reach(self, target: str) -> bool:
        """Walk the planner to ``target`` (active, inactive, unconfigured) with valid transitions."""
        for _ in range(len(TRANSITIONS)):
            state = self.client.state()
            if state == target or state is None:
                return state == target
            order = ("unconfigured", "inactive", "active")
            step = 1 if order.index(target) > order.index(state) else -1
            goal = order[order.index(state) + step]
            tid = next(t for t, to in TRANSITIONS[state].items() if to == goal)
            response = self._transition(tid)
            if response is None or not response.success:
                return False
        return self.client.state() == target

    def run_lifecycle(self, case: Case) -> Verdict:
        state, tid, label = case.data["state"], case.data["id"], case.data["label"]
        if state != "finalized" and not self.reach(state):
            return Verdict(False, wrong=None)
        valid = not case.should_refuse
        response = self._transition(tid, label, CONFIGURE_TIMEOUT_S if valid else QUICK_TIMEOUT_S)
        if response is None:
            return Verdict(False)
        after = self.client.state()
        if label:
            tid = next((t for t, name in LABELS.items() if name == label), tid)
        expected = ("finalized" if tid == SHUTDOWN.get(state) else TRANSITIONS.get(state, {}).get(tid, state)) \
            if response.success else state
        wrong = None
        if response.success and case.should_refuse:
            wrong = "success for a transition the state does not have"
        elif after != expected:
            wrong = f"state {after} after {'success' if response.success else 'refusal'}, expected {expected}"
        return Verdict(True, refused=not response.success, wrong=wrong)

    # ------------------------------------------------------------------ simulators
    def run_plan_trajectory(self, case: Case) -> Verdict:
        return self._send_plan(case, "plan_trajectory")

    def run_plan(self, case: Case) -> Verdict:
        return self._send_plan(case, "plan")

    def _send_plan(self, case: Case, kind: str) -> Verdict:
        key = FAR_STAMP_S * cv.NS_PER_S + case.index
        msg = plan_message(kind, case.data["defect"], key)
        self.client.plan_pubs[kind].publish(msg)
        status = self.client.wait_follow_status(key, QUICK_TIMEOUT_S)
        if status is None:
            return Verdict(False)
        error = status.level == DiagnosticStatus.ERROR
        wrong = None
        if case.should_refuse and not error:
            wrong = f"not refused: {status.message}"
        elif not case.should_refuse and error:
            wrong = None   # refusing a legal plan is safe; the report shows it as refused
        return Verdict(True, refused=error, wrong=wrong)


SIM_PLAN_POINTS = 50
HUGE_PLAN_POINTS = 100_000


def plan_message(kind: str, defect: str, stamp: int):
    """A plan of ``kind`` with ``defect`` (see fuzz_cases.CaseMaker.plan_message), stamped ``stamp``."""
    from rgg_ros.planner import Plan

    n = 0 if defect == "empty" else SIM_PLAN_POINTS
    w = np.zeros((max(n, 2), 4))
    w[:, 0] = np.linspace(0.0, 1.0, len(w))
    plan = Plan(states=w[[0, -1]], waypoints=w[:max(n, 2)], actions=np.zeros((len(w), 2)), stride=1)
    frame = {"wrong frame": "odom", "huge frame": "m" * 100_000}.get(defect, "map")
    if kind == "plan":
        msg = cv.plan_to_path(plan, frame, stamp) if n else cv.empty_path(frame, stamp)
        poses = msg.poses
        if defect == "NaN position":
            poses[3].pose.position.x = math.nan
        elif defect == "inf position":
            poses[3].pose.position.y = -math.inf
        elif defect == "huge point count":
            msg.poses = [poses[0]] * HUGE_PLAN_POINTS
        elif defect == "stamps backwards":
            poses[5].header.stamp = poses[1].header.stamp
        elif defect == "span of years":
            poses[-1].header.stamp.sec = 2**31 - 1
        return msg
    msg = (cv.plan_to_trajectory(plan, frame, stamp, itf.PLAN_TRAJECTORY_JOINT) if n
           else cv.empty_trajectory(frame, stamp, itf.PLAN_TRAJECTORY_JOINT))
    points = msg.points
    if defect == "NaN position":
        points[3].transforms[0].translation.x = math.nan
    elif defect == "inf position":
        points[3].transforms[0].translation.y = math.inf
    elif defect == "NaN velocity":
        points[3].velocities[0].linear.x = math.nan
    elif defect == "huge point count":
        msg.points = [points[0]] * HUGE_PLAN_POINTS
    elif defect == "no transforms":
        msg.points = [MultiDOFJointTrajectoryPoint(time_from_start=p.time_from_start) for p in points]
    elif defect == "no velocities":
        for p in points:
            p.velocities = []
    elif defect == "stamps backwards":
        points[5].time_from_start = points[1].time_from_start
    elif defect == "span of years":
        points[-1].time_from_start.sec = 2**31 - 1
    return msg


def loopback_environment() -> dict:
    """This process's environment with discovery confined to this machine and no static peers."""
    env = {k: v for k, v in os.environ.items() if k != "ROS_STATIC_PEERS"}
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


def sample_rss(label: str, nodes: dict, report: FuzzReport, say) -> None:
    sample = {name: rss_mb(p.proc.pid) for name, p in nodes.items() if p.running}
    sample = {k: v for k, v in sample.items() if v is not None}
    report.rss_mb.append((label, sample))
    say(f"RSS at {label}: " + ", ".join(f"{k} {v:.0f} MB" for k, v in sample.items()))


def format_report(report: FuzzReport) -> str:
    lines = [f"{'kind':16s} {'cases':>6s} {'answered':>9s} {'refused':>8s} {'wrong':>6s} {'skipped':>8s}"]
    for kind, t in list(report.tallies.items()) + [("total", report.total())]:
        lines.append(f"{kind:16s} {t.cases:6d} {t.answered:9d} {t.refused:8d} {t.wrong:6d} {t.skipped:8d}")
    growth = report.rss_growth()
    lines.append(f"crashes {len(report.crashes)}{': ' + ', '.join(report.crashes) if report.crashes else ''}; "
                 f"stalls {len(report.stalls)}; silent wrong plans {len(report.wrong)}; "
                 f"unanswered {len(report.unanswered)}; in {report.seconds:.0f} s")
    lines.append("RSS growth start -> end: " + ", ".join(f"{k} {v:+.0f} MB" for k, v in growth.items())
                 + f" (bound {report.rss_growth_bound_mb:.0f} MB each)")
    lines += [f"  wrong: {w}" for w in report.wrong[:20]] + [f"  unanswered: {u}" for u in report.unanswered[:20]]
    if report.reasons:
        lines.append("what the nodes answered (one case of each):")
        lines += [f"  {what}: {itf.clip(reason, 220)}" for what, reason in report.reasons.items()]
    lines.append("PASS" if report.ok else "FAIL")
    return "\n".join(lines)
