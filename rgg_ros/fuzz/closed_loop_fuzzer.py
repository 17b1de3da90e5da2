"""``rgg bench fuzz`` for the closed-loop domains (block stacking, locomotion): planner_node serving
a kuka-stacking or hopper-medium bundle and a lockstep sim_bridge_node of that env, each in its own
process on one ROS domain, discovery kept on this machine.

A client with default QoS sends the cases of ``fuzz_cases.closed_loop_cases``: labelled states on
``observation`` (bad values, sizes, names, labels, goal orders; valid ones, odd stamps, bursts),
Maze2D-style requests the planner cannot serve, parameters and lifecycle transitions (as for
Maze2D), and plans on the simulator's ``plan_joint_trajectory`` stamped with the state it waits
on. A state is *answered* when its result is on ``plan_result``; *wrong* when a bad state was
planned, a valid one was not, a plan is not finite or does not start at its state, a refusal's
reason does not name the problem, or the simulator took a plan it must refuse.
"""
from __future__ import annotations

import re
import threading
import time
from collections import OrderedDict

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from lifecycle_msgs.srv import ChangeState, GetState
from nav_msgs.srv import GetPlan
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from rclpy.qos import QoSProfile
from std_msgs.msg import Float32MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from rgg_ros.fuzz.maze_fuzzer import (PLAN_TIMEOUT_S, QUICK_TIMEOUT_S, STARTUP_TIMEOUT_S, Fuzzer, FuzzReport, Verdict,
                                  stamp_ns)
from rgg_ros.fuzz.cases import Case, closed_loop_kit, reason_clue
from rgg_ros.harness.ros_waits import call_service, wait_for_subscribers, wait_until_active
from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile
from rgg_ros.domains import domain_for

SIM_NAMESPACE = "/fuzz_sim"
SIM_WAIT_S = 600.0             # the simulator waits this long for a plan: the client's cases decide
RESEND_S = 0.5                 # a labelled state goes out again this often until its result comes
RESEND_UNLABELLED_S = 5.0      # an unlabelled one (each copy is planned): only after this long
TRAJECTORY_WAIT_S = 5.0        # the planner's trajectory of a state, after its result
START_TOLERANCE = 1e-3         # knot 0 of a plan is the state it was planned from (float32 on the wire)
KEEP = 5000                    # results and trajectories kept by stamp
HUGE_POINTS = 20_000           # a plan this long is refused before it is deserialized
SIM_STEP_WAIT_S = 60.0         # a plan taken: the simulator's next state comes within this
REASONS_KEPT = 40


class ClosedLoopClient(Node):
    """Sends states, requests and plans; collects results, the planner's trajectories, the
    simulator's states and statuses."""

    def __init__(self, env: str, simulator: bool, **kwargs):
        super().__init__("fuzz_client", **kwargs)
        self.domain = domain_for(env)
        self.env = env
        self._cond = threading.Condition()
        planner = f"/{itf.PLANNER_NODE_NAME}"
        self.obs_pub = self.create_publisher(Float32MultiArray, itf.OBSERVATION.name, 10)
        self.goal_pub = self.create_publisher(PoseStamped, itf.GOAL_POSE.name, 10)
        self.get_plan = self.create_client(GetPlan, itf.GET_PLAN_SERVICE, qos_profile=QoSProfile(depth=100))
        self.set_parameters = self.create_client(SetParameters, f"{planner}/set_parameters")
        self.get_parameters = self.create_client(GetParameters, f"{planner}/get_parameters")
        self.change_state = self.create_client(ChangeState, f"{planner}/change_state")
        self.get_state = self.create_client(GetState, f"{planner}/get_state")
        self.results: OrderedDict[int, DiagnosticStatus] = OrderedDict()
        self.trajectories: OrderedDict[int, JointTrajectory] = OrderedDict()
        self.sent: set[int] = set()          # stamps of the labelled states sent
        self.unmatched: list[DiagnosticStatus] = []   # results stamped by the node (not by us)
        self.plan_problems: list[str] = []
        self.refused_stamps: set[int] = set()   # states that must not be planned
        self.create_subscription(DiagnosticStatus, itf.PLAN_RESULT.name, self._on_result, qos_profile(itf.PLAN_RESULT))
        self.create_subscription(JointTrajectory, itf.PLAN_JOINT_TRAJECTORY.name, self._on_trajectory,
                                 qos_profile(itf.PLAN_JOINT_TRAJECTORY))
        self.create_subscription(DiagnosticArray, itf.DIAGNOSTICS.name, self._on_diagnostics, 100)
        self.follow_statuses: dict[int, list[DiagnosticStatus]] = {}
        self.sim_states = 0
        self.sim_awaited: tuple[int, np.ndarray] | None = None   # (stamp, values) the simulator waits on
        self.sim_plan_pub = None
        if simulator:
            self.sim_plan_pub = self.create_publisher(JointTrajectory,
                                                      f"{SIM_NAMESPACE}/{itf.PLAN_JOINT_TRAJECTORY.name}", 10)
            # stacking: the gripper's part of each plan, which the simulator pairs with the arm's by stamp
            self.sim_attach_pub = self.create_publisher(JointTrajectory, f"{SIM_NAMESPACE}/{itf.PLAN_ATTACH.name}", 10)
            self.create_subscription(Float32MultiArray, f"{SIM_NAMESPACE}/{itf.OBSERVATION.name}", self._on_sim_state,
                                     10)
        self._stamp = 0

    # ------------------------------------------------------------------ callbacks
    def _on_result(self, status) -> None:
        key = int(cv.status_values(status).get(itf.PlanKeys.GOAL_STAMP, -1))
        with self._cond:
            if key in self.sent:
                self.results[key] = status
                while len(self.results) > KEEP:
                    self.results.popitem(last=False)
            else:
                self.unmatched.append(status)
            self._cond.notify_all()

    def _on_trajectory(self, msg) -> None:
        stamp = cv.stamp_to_ns(msg.header.stamp)
        values = np.array([list(p.positions) + list(p.velocities) + list(p.effort) for p in msg.points],
                          dtype=np.float64) if msg.points else np.zeros((0, 0))
        with self._cond:
            if values.size and not np.isfinite(values).all():
                self.plan_problems.append(f"trajectory stamped {stamp}: a value is NaN or inf")
            if msg.points and stamp in self.refused_stamps:
                self.plan_problems.append(f"trajectory stamped {stamp}: a plan for a state that must be refused")
            self.trajectories[stamp] = msg
            while len(self.trajectories) > KEEP:
                self.trajectories.popitem(last=False)
            self._cond.notify_all()

    def _on_diagnostics(self, msg) -> None:
        with self._cond:
            for s in msg.status:
                if s.name == itf.FOLLOW_STATUS_NAME:
                    key = int(cv.status_values(s).get(itf.FollowKeys.PLAN_STAMP, -1))
                    self.follow_statuses.setdefault(key, []).append(s)
            self._cond.notify_all()

    def _on_sim_state(self, msg) -> None:
        try:
            obs = lm.observation_from_msg(msg)
        except ValueError:
            return
        with self._cond:
            self.sim_states += 1
            if obs.stamp_ns is not None:
                self.sim_awaited = (obs.stamp_ns, obs.values)
            self._cond.notify_all()

    # ------------------------------------------------------------------ what the Maze2D runners use
    @property
    def sim_odom(self) -> dict:
        return {"lockstep": self.sim_states}

    def remember_start(self, stamp: int, xy) -> None:
        with self._cond:
            self.sent.add(int(stamp))

    def now_stamp(self) -> tuple[int, int]:
        return divmod(self.get_clock().now().nanoseconds, cv.NS_PER_S)

    def wait_result(self, key: int, timeout_s: float) -> DiagnosticStatus | None:
        with self._cond:
            self.sent.add(int(key))
            self._cond.wait_for(lambda: key in self.results, timeout_s)
            return self.results.pop(key, None)

    def state(self) -> str | None:
        response = call_service(self.get_state, GetState.Request(), QUICK_TIMEOUT_S)
        return None if response is None else response.current_state.label

    # ------------------------------------------------------------------ stamps
    def fresh_stamp(self) -> int:
        self._stamp += 1
        return self.get_clock().now().nanoseconds + self._stamp


def observation_message(values, names, stamp: int | None, step, goal, labels) -> Float32MultiArray:
    """A state as a peer labels it (``locomotion_messages.observation_msg``), any part left out or odd."""
    msg = Float32MultiArray(data=[float(v) for v in values])
    dims = []
    if names is not None:
        dims.append(MultiArrayDimension(label=lm.NAME_SEPARATOR.join(names), size=len(values), stride=len(values)))
    if stamp is not None:
        dims.append(MultiArrayDimension(label=f"{lm.STAMP_LABEL_PREFIX}{int(stamp)}", size=1, stride=1))
    if step is not None:
        dims.append(MultiArrayDimension(label=f"{lm.STEP_LABEL_PREFIX}{int(step)}", size=1, stride=1))
    if goal is not None:
        text = lm.NAME_SEPARATOR.join(str(int(g)) if float(g).is_integer() else repr(float(g)) for g in goal)
        dims.append(MultiArrayDimension(label=f"{lm.GOAL_LABEL_PREFIX}{text}", size=1, stride=1))
    dims += [MultiArrayDimension(label=label, size=1, stride=1) for label in labels]
    msg.layout.dim = dims
    return msg


class ClosedLoopFuzzer(Fuzzer):
    """The closed-loop cases; parameters, lifecycle, get_plan and goal_pose run as for Maze2D."""

    def __init__(self, client: ClosedLoopClient, planner, simulators, report: FuzzReport):
        super().__init__(client, planner, simulators)
        self.report = report
        self.kit = closed_loop_kit(client.domain)   # what the family's plans look like
        self.last_stamp: int | None = None
        self.planned_stamps: list[int] = []

    # ------------------------------------------------------------------ states
    def _resolve_stamp(self, stamp) -> int | None:
        if stamp is None:
            return None
        if stamp == "fresh":
            return self.client.fresh_stamp()
        if stamp == "older":   # than the newest state sent (the last one may have had an odd stamp)
            return self.client.fresh_stamp() - 60 * cv.NS_PER_S
        if stamp == "earlier":
            earlier = [s for s in self.planned_stamps[:-1] if s != self.last_stamp]
            return int(earlier[-1]) if earlier else self.client.fresh_stamp()
        return int(stamp)

    def _send(self, data: dict, stamp: int | None) -> None:
        msg = observation_message(data["values"], data["names"], stamp, data.get("step"), data.get("goal"),
                                  data.get("labels", ()))
        with self.client._cond:
            if stamp is not None:
                self.client.sent.add(stamp)
                self.client.results.pop(stamp, None)
                self.client.trajectories.pop(stamp, None)
                if data["expect"] == "refuse":
                    self.client.refused_stamps.add(stamp)
                else:
                    self.client.refused_stamps.discard(stamp)
        self.client.obs_pub.publish(msg)
        if stamp is not None:
            self.last_stamp = stamp
        return msg

    def _await_result(self, data: dict, stamp: int | None, timeout_s: float = PLAN_TIMEOUT_S):
        """Send the state until its result comes: (result, key) or (None, None)."""
        c = self.client
        with c._cond:
            c.unmatched.clear()
        msg = self._send(data, stamp)
        deadline = time.monotonic() + timeout_s
        resend = RESEND_S if stamp is not None else RESEND_UNLABELLED_S
        while time.monotonic() < deadline:
            with c._cond:
                c._cond.wait_for(lambda: (stamp in c.results) if stamp is not None else bool(c.unmatched),
                                 min(resend, max(0.0, deadline - time.monotonic())))
                if stamp is not None and stamp in c.results:
                    return c.results.pop(stamp), stamp
                if stamp is None and c.unmatched:
                    status = c.unmatched.pop(0)
                    return status, int(cv.status_values(status).get(itf.PlanKeys.GOAL_STAMP, -1))
            c.obs_pub.publish(msg)   # best-effort reader: it may have been lost (a repeat is not planned twice)
        return None, None

    def _trajectory(self, key: int, timeout_s: float = TRAJECTORY_WAIT_S):
        c = self.client
        with c._cond:
            c._cond.wait_for(lambda: key in c.trajectories, timeout_s)
            return c.trajectories.pop(key, None)

    def _judge_state(self, case: Case, data: dict, status, key) -> Verdict:
        if status is None:
            return Verdict(False)
        values = cv.status_values(status)
        code, reason = int(values[itf.PlanKeys.CODE]), values.get(itf.PlanKeys.REASON, "")
        expect = data["expect"]
        if code != itf.PlanResultCode.NONE:
            if len(self.report.reasons) < REASONS_KEPT and case.what not in self.report.reasons:
                self.report.reasons[case.what] = f"{values.get(itf.PlanKeys.RESULT)}: {reason}"
            if expect == "plan":
                return Verdict(True, refused=True, wrong=f"a valid state refused: {values.get(itf.PlanKeys.RESULT)} "
                                                         f"{reason}")
            clue = reason_clue(case.what)
            if expect == "refuse" and clue and not re.search(clue, reason):
                return Verdict(True, refused=True, wrong=f"refused, but the reason does not name the problem: {reason!r}")
            trajectory = self._trajectory(key, 1.0)
            if trajectory is not None and trajectory.points:
                return Verdict(True, refused=True, wrong="refused, yet a plan was published for the state")
            return Verdict(True, refused=True)
        if expect == "refuse":
            return Verdict(True, wrong=f"planned, but must be refused (result {values.get(itf.PlanKeys.RESULT)})")
        self.planned_stamps.append(key)
        return Verdict(True, wrong=self._plan_problem(data["values"], self._trajectory(key)))

    def _plan_problem(self, values, trajectory) -> str | None:
        """Why the planner's trajectory is no plan from ``values`` (None if it is)."""
        if trajectory is None:
            return "planned, but no plan_joint_trajectory with the state's stamp"
        if not trajectory.points:
            return "planned, but its plan_joint_trajectory is empty"
        first = np.asarray(trajectory.points[0].positions, dtype=np.float64)
        state = np.asarray(values, dtype=np.float32).astype(np.float64)
        first, expected = self.kit.plan_start(state, first)
        if first.shape != expected.shape or np.max(np.abs(first - expected)) > START_TOLERANCE:
            return f"the plan starts at {np.round(first, 4).tolist()}, its state at {np.round(expected, 4).tolist()}"
        return None

    def _run_state(self, case: Case) -> Verdict:
        data = dict(case.data)
        stamp = self._resolve_stamp(data["stamp"])
        status, key = self._await_result(data, stamp)
        return self._judge_state(case, data, status, key)

    run_state = run_label = run_valid_state = run_stamp = run_goal = _run_state

    def run_burst(self, case: Case) -> Verdict:
        """States back to back (or while one is planned): each answered (planned, refused or BUSY)
        unless the best-effort reader dropped it for a newer one; the last valid one is planned."""
        c = self.client
        states = [dict(s, step=0, goal=[int(g) for g in np.random.default_rng(case.index).permutation(4)]
                       if c.env.endswith("-conditional") else None, labels=()) for s in case.data["states"]]
        stamps = [c.fresh_stamp() for _ in states]
        for s, stamp in zip(states[:-1], stamps[:-1]):
            self._send(s, stamp)
            if case.data["gap_s"]:
                time.sleep(case.data["gap_s"])
        status, _ = self._await_result(states[-1], stamps[-1])   # sends the last one
        last = self._judge_state(case, states[-1], status, stamps[-1])
        wrong = [last.wrong] if last.wrong else []
        with c._cond:
            c._cond.wait_for(lambda: all(s in c.results for s in stamps[:-1]), 2.0)
            got = {s: c.results.pop(s) for s in stamps[:-1] if s in c.results}
        for i, (s, stamp) in enumerate(zip(states[:-1], stamps[:-1])):
            if stamp not in got:
                continue   # dropped by the best-effort reader for a newer state: never planned
            code = int(cv.status_values(got[stamp])[itf.PlanKeys.CODE])
            if s["expect"] == "refuse" and code == itf.PlanResultCode.NONE:
                wrong.append(f"state {i}: planned, but must be refused")
        return Verdict(last.answered, refused=last.refused, wrong="; ".join(wrong) or None)

    def run_get_plan(self, case: Case) -> Verdict:
        """A GetPlan call to a planner without goals: an empty plan, and a result saying why."""
        goal_stamp = self.client.fresh_stamp()
        with self.client._cond:
            self.client.sent.add(goal_stamp)   # its result goes out before the response
        request = self._request(dict(case.data, goal_stamp=divmod(goal_stamp, cv.NS_PER_S)))
        verdict = self._judge_response(call_service(self.client.get_plan, request, PLAN_TIMEOUT_S), request, True)
        return self._judge_reason(case, verdict, goal_stamp)

    def run_goal_pose(self, case: Case) -> Verdict:
        stamp = self.client.fresh_stamp()
        from rgg_ros.fuzz.maze_fuzzer import _pose

        self.client.sent.add(stamp)
        self.client.goal_pub.publish(_pose(case.data["goal"], case.data["frame"], divmod(stamp, cv.NS_PER_S)))
        return self._judge_reason(case, Verdict(True, refused=True), stamp)

    def _judge_reason(self, case: Case, verdict: Verdict, stamp: int) -> Verdict:
        status = self.client.wait_result(stamp, QUICK_TIMEOUT_S)
        if status is None:
            return Verdict(False)
        values = cv.status_values(status)
        reason = values.get(itf.PlanKeys.REASON, "")
        if case.what not in self.report.reasons:
            self.report.reasons[case.what] = f"{values.get(itf.PlanKeys.RESULT)}: {reason}"
        if int(values[itf.PlanKeys.CODE]) == itf.PlanResultCode.NONE:
            return Verdict(True, wrong="planned, but must be refused")
        clue = reason_clue(case.what)
        if verdict.wrong is None and clue and not re.search(clue, reason):
            return Verdict(True, refused=True, wrong=f"refused, but the reason does not name the problem: {reason!r}")
        return verdict

    # ------------------------------------------------------------------ simulator
    def _sim_state(self, timeout_s: float = QUICK_TIMEOUT_S):
        c = self.client
        with c._cond:
            c._cond.wait_for(lambda: c.sim_awaited is not None, timeout_s)
            return c.sim_awaited

    def run_joint_trajectory(self, case: Case) -> Verdict:
        awaited = self._sim_state()
        if awaited is None:
            return Verdict(False)
        stamp, state = awaited
        defect = case.data["defect"]
        key = FAR_STAMP if defect == "stamp of a state never published" else stamp
        msg = self._plan(defect, state, key)
        c = self.client
        with c._cond:
            c.follow_statuses.pop(key, None)
        if (gripper := self.kit.gripper_part(state, key)) is not None:   # before the arm's part, as the planner sends it
            c.sim_attach_pub.publish(gripper)
        c.sim_plan_pub.publish(msg)
        with c._cond:
            c._cond.wait_for(lambda: c.follow_statuses.get(key) or (c.sim_awaited and c.sim_awaited[0] != stamp),
                             QUICK_TIMEOUT_S)
            statuses = c.follow_statuses.pop(key, [])
            moved_on = c.sim_awaited is not None and c.sim_awaited[0] != stamp
        if statuses:
            status = statuses[0]
            level = itf.level_name(status.level)
            refused = level == "ERROR" or "ignored" in status.message
            if len(self.report.reasons) < REASONS_KEPT and case.what not in self.report.reasons:
                self.report.reasons[case.what] = f"{level}: {status.message}"
            if case.should_refuse and not refused:
                return Verdict(True, wrong=f"taken, but must be refused: {level} {status.message}")
            if not refused:
                self._wait_next_state(stamp)
            return Verdict(True, refused=refused)
        if moved_on:   # taken without a status (locomotion reports only what went wrong)
            return Verdict(True, wrong="taken, but must be refused" if case.should_refuse else None)
        return Verdict(False)

    def _wait_next_state(self, stamp: int, timeout_s: float = SIM_STEP_WAIT_S) -> None:
        c = self.client
        with c._cond:
            c._cond.wait_for(lambda: c.sim_awaited is not None and c.sim_awaited[0] != stamp, timeout_s)

    def _plan(self, defect: str, state: np.ndarray, stamp: int) -> JointTrajectory:
        """A plan for the simulator's state with ``defect`` (fuzz_cases.TRAJECTORY_DEFECTS)."""
        names, rows, vel, eff, step_ns = self.kit.simulator_plan(state)
        n = len(rows)
        times = [k * step_ns for k in range(n)]
        if defect == "NaN position":
            rows[2][0] = float("nan")
        elif defect == "inf position":
            rows[2][1] = float("inf")
        elif defect == "NaN velocity" and vel is not None:
            vel[1][0] = float("nan")
        elif defect == "NaN effort" and eff is not None:
            eff[0][0] = float("nan")
        elif defect == "efforts of the wrong size" and eff is not None:
            eff = [e + [0.0] for e in eff]
        elif defect == "wrong joint names":
            names = list(reversed(names))
        elif defect == "a point with too few values":
            rows[1] = rows[1][:-1]
        elif defect == "times going backwards":
            times[3] = times[1]
        elif defect == "span of years":
            times[-1] = (2**31 - 1) * cv.NS_PER_S
        elif defect == "beyond the limits":
            rows, eff = self.kit.past_the_limits(rows, eff)
        msg = JointTrajectory(header=cv.header("map", stamp), joint_names=names)
        if defect == "empty":
            return msg
        count = HUGE_POINTS if defect == "huge point count" else n
        points = []
        for k in range(count):
            i = min(k, n - 1)
            p = JointTrajectoryPoint(positions=rows[i])
            if vel is not None:
                p.velocities, p.effort = vel[i], eff[i]
            p.time_from_start.sec, p.time_from_start.nanosec = divmod(int(times[i] if k < n else times[-1] + k), cv.NS_PER_S)
            points.append(p)
        msg.points = points
        return msg


FAR_STAMP = 10**9 * cv.NS_PER_S   # a state no episode published


def start_up(client: ClosedLoopClient, fuzzer: ClosedLoopFuzzer, planner, simulators: dict, say) -> None:
    if not wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_TIMEOUT_S, alive=lambda: planner.running):
        raise RuntimeError(f"planner_node did not become active\n{planner.log_tail()}")
    for sim in simulators.values():
        if not wait_for_subscribers(client.sim_plan_pub, timeout_s=STARTUP_TIMEOUT_S):
            raise RuntimeError(f"sim_bridge_node did not subscribe\n{sim.log_tail()}")
        if fuzzer._sim_state(STARTUP_TIMEOUT_S) is None:
            raise RuntimeError(f"sim_bridge_node published no state\n{sim.log_tail()}")
    wait_for_subscribers(client.obs_pub, timeout_s=STARTUP_TIMEOUT_S)
    for c in (client.get_plan, client.set_parameters, client.get_parameters):
        c.wait_for_service(timeout_sec=STARTUP_TIMEOUT_S)
    from rgg_ros.nodes.planner_parameters import PARAMETERS

    fuzzer.read_originals([p.name for p in PARAMETERS if not p.read_only])
    # Warm-up: the first plan allocates what every later one reuses; memory is sampled after it.
    task = client.domain.episode_tasks(0, 1, multi_task=True)[0]
    goal = None if task.goal is None or not client.env.endswith("-conditional") else [int(g) for g in task.goal]
    data = dict(values=list(task.start), names=tuple(client.domain.layout.observations), step=0, goal=goal,
                expect="plan")
    status, _ = fuzzer._await_result(data, client.fresh_stamp(), STARTUP_TIMEOUT_S)
    if status is None or int(cv.status_values(status)[itf.PlanKeys.CODE]) != itf.PlanResultCode.NONE:
        raise RuntimeError(f"the warm-up state was not planned: {None if status is None else status.message}\n"
                           f"{planner.log_tail()}")
    say("nodes up; warm-up plan done")


__all__ = ["ClosedLoopClient", "ClosedLoopFuzzer", "start_up", "SIM_NAMESPACE", "SIM_WAIT_S", "stamp_ns"]
