"""The headless closed loop: planner_node and sim_bridge_node as separate processes over DDS on
their own domain, watched (and optionally recorded to a bag) from this process.

Two protocols: Maze2D (one plan per episode, odometry recorded every 10th message) and, with
``closed_loop``, locomotion (the simulator steps in lockstep with a plan per control step; every
state and plan is recorded, and the monitor counts the states as progress).

Order: recorder and monitor first (so nothing they should see is missed), then the planner,
waited for until active, then the simulator, which runs the episodes. Every child process is
stopped again whatever happens.
"""
from __future__ import annotations

import json
import shutil
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from rgg_ros.interface import topics as itf
from rgg_ros.harness.bag_recorder import BagRecorder
from rgg_ros.harness.launcher import PLANNER_MODULE, SIM_BRIDGE_MODULE, NodeProcess
from rgg_ros.harness.ros_waits import wait_until_active
from rgg_ros.interface.qos import qos_profile
from rgg_ros.harness.ros_context import spinning_context

LOCOMOTION_EPISODE_STEPS = 1000   # the locomotion simulators' time limit
DEMO_DOMAIN_ID = 77            # the demo's own ROS domain (override with --domain-id)
PLANNER_STARTUP_TIMEOUT_S = 180.0   # import torch, load and check the bundle: slow on a busy CPU
# An episode is 300-800 simulated steps (well under a second when nothing else runs) plus one
# plan; this bound only catches a stuck loop.
EPISODE_TIMEOUT_S = 180.0
DRAIN_S = 1.0                  # after the last episode, time for its diagnostics to arrive
POLL_S = 0.1
HEARTBEAT_S = 10.0             # how often a slow start-up says it is still going
PROGRESS_EVERY_S = 30.0        # how often a running locomotion episode says how far it is
# Locomotion: one plan per control step (about 0.15 s for the shipped hopper-medium planner on a
# free core, several times that on a loaded one); an episode may take this long per step.
STEP_TIMEOUT_S = 2.0
# What a locomotion run records: every state, the planner's input and every plan (no decimation).
CLOSED_LOOP_RECORDED_TOPICS = (itf.OBSERVATION, *itf.LOCOMOTION_RECORDED_TOPICS)
# The recorder logs each message under the simulated time it arrived at: bag and stamps line up.
SIM_TIME = Parameter("use_sim_time", Parameter.Type.BOOL, True)


@dataclass
class ClosedLoopConfig:
    env: str
    bundle: str
    method: str
    episodes: int = 3
    seed: int = 0
    multi_task: bool = False
    sampler: str = "ddim"
    n_steps: int = 8
    domain_id: int = DEMO_DOMAIN_ID
    out_dir: Path = Path("out/demo")
    record: bool = True
    planner_params: dict = field(default_factory=dict)   # more planner_node parameters
    closed_loop: bool = False      # locomotion: lockstep, a plan per control step
    max_steps: int = 0             # closed loop: steps per episode (0: the simulator's time limit)
    topics: tuple | None = None    # what to record (None: the family's list, rgg_ros.families)
    sim_params: dict = field(default_factory=dict)       # more sim_bridge_node parameters

    @property
    def bag_path(self) -> Path:
        return Path(self.out_dir) / "bag"

    @property
    def episode_timeout_s(self) -> float:
        """How long one episode may take before the run is called stuck."""
        if not self.closed_loop:
            return EPISODE_TIMEOUT_S
        return EPISODE_TIMEOUT_S + STEP_TIMEOUT_S * (self.max_steps or LOCOMOTION_EPISODE_STEPS)

    @property
    def recorded_topics(self) -> tuple:
        if self.topics is not None:
            return tuple(self.topics)
        from rgg_ros.families import env_part

        return tuple(env_part(self.env, "recorded_topics"))


@dataclass
class ClosedLoopResult:
    episodes: list[dict] = field(default_factory=list)
    plan_statuses: list[dict] = field(default_factory=list)   # the planner's per-plan diagnostics
    failures: list[str] = field(default_factory=list)
    bag_path: Path | None = None
    recorded: dict = field(default_factory=dict)   # topic -> messages written
    received: dict = field(default_factory=dict)   # topic -> messages received
    planner_startup_s: float = float("nan")
    wall_s: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.failures


EpisodeCallback = Callable[[dict, "dict | None"], None]   # (episode result, latest plan status)


class LoopMonitor(Node):
    """Collects episode results and the planner's per-plan diagnostics as they arrive."""

    def __init__(self, on_episode: EpisodeCallback, count_states: bool = False, watch_blocks: bool = False,
                 **kwargs):
        super().__init__("closed_loop_monitor", **kwargs)
        self.episodes: list[dict] = []
        self.states = 0        # joint_states received (closed loop: the control steps so far)
        self.plan_statuses: list[dict] = []
        self._lock = threading.Lock()
        self._on_episode = on_episode
        self.create_subscription(String, itf.EPISODE.name, self._episode, qos_profile(itf.EPISODE))
        self.create_subscription(DiagnosticArray, itf.DIAGNOSTICS.name, self._diagnostics, qos_profile(itf.DIAGNOSTICS))
        if count_states:
            self.create_subscription(JointState, itf.JOINT_STATES.name, self._state, qos_profile(itf.JOINT_STATES))
        if watch_blocks:   # stacking: the simulator waits for a reader of every topic of its own
            self.create_subscription(PoseArray, itf.BLOCK_POSES.name, lambda msg: None, qos_profile(itf.BLOCK_POSES))

    def _state(self, msg: JointState) -> None:
        with self._lock:
            self.states += 1

    def _episode(self, msg: String) -> None:
        result = json.loads(msg.data)
        with self._lock:
            self.episodes.append(result)
            latest_plan = self.plan_statuses[-1] if self.plan_statuses else None
        self._on_episode(result, latest_plan)

    def _diagnostics(self, msg: DiagnosticArray) -> None:
        with self._lock:
            for s in msg.status:
                if s.name == itf.PLAN_STATUS_NAME:
                    self.plan_statuses.append({"level": itf.level_name(s.level), "message": s.message,
                                               **{kv.key: kv.value for kv in s.values}})

    def count(self) -> int:
        with self._lock:
            return len(self.episodes)


def planner_parameters(cfg: ClosedLoopConfig) -> dict:
    # The simulator stamps everything with its own time (/clock): the planner plans on it too.
    return {"bundle": cfg.bundle, "method": cfg.method, "sampler": cfg.sampler, "n_steps": cfg.n_steps,
            "seed": cfg.seed, "use_sim_time": True, **cfg.planner_params}


def sim_parameters(cfg: ClosedLoopConfig) -> dict:
    if cfg.closed_loop:
        # Every topic of the locomotion simulator has the recorder and one more reader (observation:
        # the planner; joint_states, episode, /diagnostics: the monitor).
        return {"env": cfg.env, "episodes": cfg.episodes, "seed": cfg.seed, "max_steps": cfg.max_steps,
                "wait_for_plan": True, "wait_after_episodes": True, "min_subscribers": 2 if cfg.record else 1,
                **cfg.sim_params}
    return _maze_sim_parameters(cfg)


def _maze_sim_parameters(cfg: ClosedLoopConfig) -> dict:
    # Each of the simulator's topics has two readers here (odom, goal_pose: the planner and the
    # recorder; episode, /diagnostics: the monitor and the recorder), one without a recorder. The
    # simulator starts an episode only once they are all matched, so nothing is missed. It stays up
    # after its episodes (wait_after_episodes) until the recorder has drained and this loop stops it.
    return {"env": cfg.env, "episodes": cfg.episodes, "seed": cfg.seed, "multi_task": cfg.multi_task,
            "rate": 0.0, "wait_for_plan": True, "wait_after_episodes": True, "min_subscribers": 2 if cfg.record else 1}


def run_closed_loop(cfg: ClosedLoopConfig, say: Callable[[str], None] = print,
                    on_episode: EpisodeCallback = lambda episode, plan: None) -> ClosedLoopResult:
    out = ClosedLoopResult()
    out_dir = Path(cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, planner_parameters(cfg), cfg.domain_id,
                          out_dir / f"{itf.PLANNER_NODE_NAME}.log")
    sim = NodeProcess(itf.SIM_BRIDGE_NODE_NAME, SIM_BRIDGE_MODULE, sim_parameters(cfg), cfg.domain_id,
                      out_dir / f"{itf.SIM_BRIDGE_NODE_NAME}.log")
    recorder = None
    with spinning_context(cfg.domain_id) as ros:
        monitor = ros.add(LoopMonitor(on_episode, count_states=cfg.closed_loop,
                                      watch_blocks=itf.BLOCK_POSES in cfg.recorded_topics, context=ros.context))
        if cfg.record:
            if cfg.bag_path.exists():
                shutil.rmtree(cfg.bag_path)   # rosbags never overwrites; the demo owns out_dir
            recorder = ros.add(BagRecorder(cfg.bag_path, topics=cfg.recorded_topics,
                                           decimate={} if cfg.closed_loop else None, context=ros.context,
                                           parameter_overrides=[SIM_TIME]))
            out.bag_path = cfg.bag_path
        try:
            say(f"starting {itf.PLANNER_NODE_NAME} (bundle {cfg.bundle}, method {cfg.method}, "
                f"sampler {cfg.sampler}{'-' + str(cfg.n_steps) if cfg.n_steps else ''}) on ROS domain {cfg.domain_id}")
            planner.start()
            t0 = time.monotonic()
            if not _wait_active_saying(monitor, planner, say):
                out.failures.append(f"{itf.PLANNER_NODE_NAME} did not become active "
                                    f"(exit code {planner.returncode}); its log ends:\n{planner.log_tail()}")
                return out
            out.planner_startup_s = time.monotonic() - t0
            say(f"{itf.PLANNER_NODE_NAME} active after {out.planner_startup_s:.1f} s; starting "
                f"{itf.SIM_BRIDGE_NODE_NAME} ({cfg.env}, {cfg.episodes} episode(s), seed {cfg.seed})")
            sim.start()
            _wait_for_episodes(cfg, monitor, planner, sim, out, say)
            if recorder is not None:
                time.sleep(DRAIN_S)
        finally:
            for proc in (sim, planner):
                was_running = proc.running     # one that died already was reported above
                code = proc.stop()
                if was_running and code not in (None, 0):
                    out.failures.append(f"{proc.name} exited with code {code}; its log ends:\n{proc.log_tail()}")
            if recorder is not None:
                recorder.close()
                out.recorded, out.received = dict(recorder.written), dict(recorder.received)
            out.episodes = sorted(monitor.episodes, key=lambda e: e["episode"])
            out.plan_statuses = list(monitor.plan_statuses)
            out.wall_s = time.monotonic() - t_start
    return out


def _wait_active_saying(monitor: LoopMonitor, planner: NodeProcess, say) -> bool:
    """Wait for the planner to become active, saying every HEARTBEAT_S that it is still loading."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < PLANNER_STARTUP_TIMEOUT_S:
        if wait_until_active(monitor, itf.PLANNER_NODE_NAME, HEARTBEAT_S, alive=lambda: planner.running):
            return True
        if not planner.running:
            return False
        say(f"  ... {itf.PLANNER_NODE_NAME} still starting ({time.monotonic() - t0:.0f} s; log {planner.log_path})")
    return False


def _wait_for_episodes(cfg, monitor: LoopMonitor, planner: NodeProcess, sim: NodeProcess,
                       out: ClosedLoopResult, say: Callable[[str], None] = lambda text: None) -> None:
    seen, deadline = 0, time.monotonic() + cfg.episode_timeout_s
    t0 = next_heartbeat = time.monotonic()
    while (n := monitor.count()) < cfg.episodes:
        if cfg.closed_loop and time.monotonic() >= next_heartbeat + PROGRESS_EVERY_S:
            # A locomotion episode takes minutes: say how far it is
            next_heartbeat = time.monotonic()
            say(f"  ... {monitor.states} states so far ({next_heartbeat - t0:.0f} s)")
        if n > seen:
            seen, deadline = n, time.monotonic() + cfg.episode_timeout_s
        for proc in (planner, sim):
            if not proc.running:
                out.failures.append(f"{proc.name} exited with code {proc.returncode} after {n} of "
                                    f"{cfg.episodes} episodes; its log ends:\n{proc.log_tail()}")
                return
        if time.monotonic() > deadline:
            out.failures.append(f"no episode result within {cfg.episode_timeout_s:.0f} s after {n} of {cfg.episodes}; "
                                f"{sim.name}'s log ends:\n{sim.log_tail()}")
            return
        time.sleep(POLL_S)
