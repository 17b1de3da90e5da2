"""sim_bridge_node in its own process refuses bad plans on /diagnostics and keeps stepping."""
import math
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry, Path
from rclpy import create_node
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from rgg_ros.harness.launcher import SIM_BRIDGE_MODULE, NodeProcess
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import wait_for_subscribers
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import plan_to_path, plan_to_trajectory, stamp_to_ns, status_values
from rgg_ros.interface.qos import qos_profile

BAD_PLAN_DOMAIN = 184
STARTUP_S, ANSWER_S = 60.0, 20.0
SIM = {"env": "maze2d-umaze", "rate": 100.0, "wait_for_plan": False}


def _plan(n=5):
    import numpy as np

    from rgg_ros.planner import Plan

    w = np.zeros((n, 4))
    w[:, 0] = np.linspace(1.0, 2.0, n)
    return Plan(states=w[[0, -1]], waypoints=w, actions=np.zeros((n, 2)), stride=1)


class Watcher:
    def __init__(self, node):
        self.statuses, self.odom_count = {}, 0
        self._cond = threading.Condition()
        node.create_subscription(DiagnosticArray, itf.DIAGNOSTICS.name, self._on_diagnostics, 100)
        node.create_subscription(Odometry, itf.ODOM.name, self._on_odom, 10)

    def _on_diagnostics(self, msg):
        with self._cond:
            for s in msg.status:
                if s.name == itf.FOLLOW_STATUS_NAME:
                    self.statuses[int(status_values(s)[itf.FollowKeys.PLAN_STAMP])] = s
            self._cond.notify_all()

    def _on_odom(self, msg):
        with self._cond:
            self.odom_count += 1

    def status(self, stamp, timeout_s):
        with self._cond:
            self._cond.wait_for(lambda: stamp in self.statuses, timeout_s)
            return self.statuses.get(stamp)


def _trajectories():
    def no_transforms(stamp):
        msg = plan_to_trajectory(_plan(), "map", stamp, "base")
        msg.points = [MultiDOFJointTrajectoryPoint() for _ in msg.points]
        return msg, "carries no transform"

    def huge(stamp):
        msg = plan_to_trajectory(_plan(2), "map", stamp, "base")
        msg.points = [msg.points[0]] * 100_000
        return msg, "100000 points, more than"   # refused before it is deserialized

    def nan(stamp):
        msg = plan_to_trajectory(_plan(), "map", stamp, "base")
        msg.points[1].transforms[0].translation.x = math.nan
        return msg, "NaN"

    def years(stamp):
        msg = plan_to_trajectory(_plan(2), "map", stamp, "base")
        msg.points[1].time_from_start.sec = 2**31 - 1
        return msg, "points span"

    def frame(stamp):
        return plan_to_trajectory(_plan(), "m" * 100_000, stamp, "base"), "plan in frame"

    return empty, no_transforms, huge, nan, years, frame, empty


def empty(stamp):
    """The planner's 'no plan' answer: the simulator holds its position (OK), before and after refusals."""
    return MultiDOFJointTrajectory(header=plan_to_trajectory(_plan(), "map", stamp, "base").header), None


def _paths():
    def nan(stamp):
        path = plan_to_path(_plan(), "map", stamp)
        path.poses[0].pose.position.y = math.inf
        return path, "NaN or inf"

    def backwards(stamp):
        path = plan_to_path(_plan(), "map", stamp)
        path.poses[3].header.stamp = path.poses[1].header.stamp
        return path, "increase strictly"

    return nan, backwards


def test_bad_plans_are_refused_on_diagnostics_and_the_simulator_keeps_stepping(tmp_path):
    nodes = [NodeProcess(itf.SIM_BRIDGE_NODE_NAME, SIM_BRIDGE_MODULE, {**SIM, "follow": follow}, BAD_PLAN_DOMAIN,
                         tmp_path / f"sim_{follow}.log", remaps={"__ns": f"/{follow}_sim"})
             for follow in (itf.PLAN_TRAJECTORY.name, itf.PLAN.name)]
    cases = [(nodes[0], MultiDOFJointTrajectory, itf.PLAN_TRAJECTORY, make) for make in _trajectories()]
    cases += [(nodes[1], Path, itf.PLAN, make) for make in _paths()]
    with spinning_context(BAD_PLAN_DOMAIN) as ros, nodes[0], nodes[1]:
        client = ros.add(create_node("plan_sender", context=ros.context))
        watchers = {id(n): Watcher(ros.add(create_node(f"watch_{i}", context=ros.context, namespace=n.remaps["__ns"])))
                    for i, n in enumerate(nodes)}
        publishers = {}
        for node, msg_type, topic, _ in cases:
            key = (id(node), topic.name)
            if key not in publishers:
                publishers[key] = client.create_publisher(msg_type, f"{node.remaps['__ns']}/{topic.name}",
                                                          qos_profile(topic.reader_qos))
        for pub in publishers.values():
            assert wait_for_subscribers(pub, timeout_s=STARTUP_S), "\n".join(n.log_tail() for n in nodes)
        for i, (node, _, topic, make) in enumerate(cases):
            stamp = 10**9 + i
            msg, problem = make(stamp)
            publishers[(id(node), topic.name)].publish(msg)
            status = watchers[id(node)].status(stamp_to_ns(msg.header.stamp), ANSWER_S)
            assert status is not None, f"no answer to {make.__name__} on {topic.name}\n{node.log_tail()}"
            if problem is None:
                assert status.level == DiagnosticStatus.OK and "holding position" in status.message, status.message
            else:
                assert status.level == DiagnosticStatus.ERROR, status.message
                assert problem in status.message, status.message
            assert node.running, node.log_tail()
        for node, _, topic, _ in cases[:1] + cases[-1:]:   # raw bytes no message reads from, on each topic
            publishers[(id(node), topic.name)].publish(b"\x00\x01\x00\x00\x07\x00")
            status = watchers[id(node)].status(-1, ANSWER_S)
            assert status is not None, f"no answer to a truncated message on {topic.name}\n{node.log_tail()}"
            assert status.level == DiagnosticStatus.ERROR and "refused: malformed message (" in status.message, \
                status.message
            assert node.running and "callback failed" not in node.log_tail(), node.log_tail()
        for node in nodes:   # still stepping: odometry keeps coming
            w = watchers[id(node)]
            before = w.odom_count
            time.sleep(0.5)
            assert w.odom_count > before and node.running, node.log_tail()


def test_ctrl_c_or_sigterm_ends_every_simulator_cleanly_mid_episode(tmp_path):
    """SIGINT or SIGTERM while an episode waits for its plan: exit code 0 within 2 s and no traceback,
    for the Maze2D and both lockstep simulators; Ctrl-C pressed twice, the second may end the process
    at once (by the signal), still without a traceback."""
    import signal

    for env in ("maze2d-umaze", "hopper-medium", "kuka-stacking"):
        for presses, sig in ((1, signal.SIGINT), (2, signal.SIGINT), (1, signal.SIGTERM)):
            node = NodeProcess(itf.SIM_BRIDGE_NODE_NAME, SIM_BRIDGE_MODULE, {"env": env}, BAD_PLAN_DOMAIN,
                               tmp_path / f"{env}-{presses}-{sig}.log")
            with node:
                deadline = time.monotonic() + STARTUP_S
                while "episode 0" not in node.log_tail() and time.monotonic() < deadline and node.running:
                    time.sleep(0.1)
                assert "episode 0" in node.log_tail(), node.log_tail()
                t0 = time.monotonic()
                for _ in range(presses):
                    node.proc.send_signal(sig)
                    time.sleep(0.2)
                node.proc.wait(ANSWER_S)
                assert time.monotonic() - t0 < 2.0, (env, sig, node.log_tail())
                ends = (0,) if presses == 1 else (0, -signal.SIGINT)
                assert node.returncode in ends and "Traceback" not in node.log_tail(), (env, presses, node.log_tail())
