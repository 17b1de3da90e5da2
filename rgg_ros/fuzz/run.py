"""``rgg bench fuzz``'s entry point: start the nodes, the client and the fuzzer of the env's kind
(the Maze2D fuzzer of ``fuzz``, the joint-space one of ``fuzz_closed_loop``), run the cases and
write the report. Above both fuzzers, so neither imports the other's module.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Callable

from rgg_ros.domains import domain_for
from rgg_ros.fuzz.maze_fuzzer import (PLAN_TIMEOUT_S, REPORT_EVERY, SIM_NAMESPACES, SIM_RATE_HZ, STARTUP_TIMEOUT_S,
                                  FuzzClient, FuzzConfig, Fuzzer, FuzzReport, Tally, loopback_environment,
                                  sample_rss)
from rgg_ros.fuzz.cases import Case, make_cases
from rgg_ros.fuzz.closed_loop_fuzzer import SIM_NAMESPACE, SIM_WAIT_S, ClosedLoopClient, ClosedLoopFuzzer, start_up
from rgg_ros.harness.launcher import PLANNER_MODULE, SIM_BRIDGE_MODULE, NodeProcess
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import call_service, wait_for_subscribers, wait_until_active
from rgg_ros.interface import topics as itf


def run_fuzz(cfg: FuzzConfig, say: Callable[[str], None] = print) -> FuzzReport:
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    env = loopback_environment()
    os.environ.pop("ROS_STATIC_PEERS", None)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    closed_loop = domain_for(cfg.env).closed_loop
    cases = make_cases(cfg.env, cfg.cases, cfg.seed, simulator=cfg.simulator)
    report = FuzzReport({}, rss_growth_bound_mb=cfg.rss_growth_bound_mb)
    params = {"bundle": cfg.bundle}
    if cfg.sampler is not None:
        params |= {"sampler": cfg.sampler, "n_steps": cfg.n_steps}
    if cfg.method:
        params["method"] = cfg.method
    if cfg.device != "cpu":
        params["device"] = cfg.device
    if closed_loop:
        from rgg_ros.bundle import diffuser_env

        if diffuser_env(cfg.bundle) != cfg.env:
            params["env"] = cfg.env     # a model of the dataset planning another task of it
        simulators = {"lockstep": NodeProcess(
            "sim_lockstep", SIM_BRIDGE_MODULE, {"env": cfg.env, "seed": cfg.seed, "plan_timeout": SIM_WAIT_S,
                                                "step_timeout": SIM_WAIT_S},
            cfg.domain_id, out / "sim_bridge_lockstep.log", env, remaps={"__ns": SIM_NAMESPACE})} if cfg.simulator else {}
        owner = {"joint_trajectory": "sim_bridge_node (lockstep)"}
    else:
        simulators = {kind: NodeProcess(f"sim_{kind}", SIM_BRIDGE_MODULE,
                                        {"env": cfg.env, "rate": SIM_RATE_HZ, "wait_for_plan": False, "follow": kind,
                                         "seed": cfg.seed}, cfg.domain_id, out / f"sim_bridge_{kind}.log", env,
                                        remaps={"__ns": ns})
                      for kind, ns in SIM_NAMESPACES.items()} if cfg.simulator else {}
        owner = {"plan_trajectory": "sim_bridge_node (plan_trajectory)", "plan": "sim_bridge_node (plan)"}
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, params, cfg.domain_id, out / "planner_node.log", env)
    nodes = {"planner_node": planner, **{f"sim_bridge_node ({k})": p for k, p in simulators.items()}}
    t0 = time.monotonic()
    try:
        for node in nodes.values():
            node.start()
        with spinning_context(cfg.domain_id) as ros:
            if closed_loop:
                client = ros.add(ClosedLoopClient(cfg.env, bool(simulators), context=ros.context))
                fuzzer = ClosedLoopFuzzer(client, planner, simulators, report)
                start_up(client, fuzzer, planner, simulators, say)
            else:
                client = ros.add(FuzzClient(cfg.env, list(simulators), context=ros.context))
                fuzzer = Fuzzer(client, planner, simulators)
                _start_up(client, fuzzer, planner, simulators, say)
            _run_cases(cfg, cases, fuzzer, nodes, report, say, t0, owner)
    finally:
        for node in nodes.values():
            node.stop()
        report.seconds = time.monotonic() - t0
        (out / "fuzz.json").write_text(json.dumps(report.to_dict(), indent=2))
    return report


def _start_up(client: FuzzClient, fuzzer: Fuzzer, planner: NodeProcess, simulators: dict, say) -> None:
    if not wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_TIMEOUT_S, alive=lambda: planner.running):
        raise RuntimeError(f"planner_node did not become active\n{planner.log_tail()}")
    for kind, sim in simulators.items():
        if not wait_for_subscribers(client.plan_pubs[kind], timeout_s=STARTUP_TIMEOUT_S):
            raise RuntimeError(f"sim_bridge_node ({kind}) did not subscribe\n{sim.log_tail()}")
    wait_for_subscribers(client.goal_pub, timeout_s=STARTUP_TIMEOUT_S)
    for c in (client.get_plan, client.set_parameters, client.get_parameters):
        c.wait_for_service(timeout_sec=STARTUP_TIMEOUT_S)
    from rgg_ros.nodes.planner_parameters import PARAMETERS

    fuzzer.read_originals([p.name for p in PARAMETERS if not p.read_only])
    # Warm-up: the first plan allocates what every later one reuses; memory is sampled after it.
    home = client.home
    warm = fuzzer._request(dict(start=home, start_frame="map", start_stamp=None, goal=home, goal_frame="map",
                                goal_stamp=None))
    call_service(client.get_plan, warm, PLAN_TIMEOUT_S)
    say("nodes up; warm-up plan done")


def _run_cases(cfg: FuzzConfig, cases: list[Case], fuzzer: Fuzzer, nodes: dict, report: FuzzReport, say, t0,
               owner: dict) -> None:
    """``owner``: the node a case kind goes to, where it is not planner_node."""
    client = fuzzer.client
    sample_rss("start", nodes, report, say)
    odom_before = dict(client.sim_odom)
    for i, case in enumerate(cases, 1):
        tally = report.tallies.setdefault(case.kind, Tally())
        tally.cases += 1
        node_name = owner.get(case.kind, "planner_node")
        if node_name in report.crashes or time.monotonic() - t0 > cfg.max_seconds:
            tally.skipped += 1
            continue
        verdict = getattr(fuzzer, f"run_{case.kind}")(case)
        tally.answered += verdict.answered
        tally.refused += verdict.refused
        label = f"case {case.index} ({case.what})"
        if not verdict.answered:
            report.unanswered.append(label)
        if verdict.wrong:
            tally.wrong += 1
            report.wrong.append(f"{label}: {verdict.wrong}")
        for name, node in nodes.items():
            if not node.running and name not in report.crashes:
                report.crashes.append(name)
                say(f"{name} died (exit {node.returncode}) after {label}\n{node.log_tail()}")
        if i % REPORT_EVERY == 0:
            sample_rss(f"case {i}", nodes, report, say)
            odom_before = _check_stepping(client, odom_before, report, nodes)
    with client._cond:
        report.wrong += [f"{p}" for p in client.plan_problems]
    _check_stepping(client, odom_before, report, nodes, wait_s=1.0)
    sample_rss("end", nodes, report, say)


def _check_stepping(client: FuzzClient, before: dict, report: FuzzReport, nodes: dict, wait_s: float = 0.0) -> dict:
    """A simulator stalls when its odometry stopped since the last check (crashes are counted apart)."""
    time.sleep(wait_s)
    with client._cond:
        now = dict(client.sim_odom)
    for name, count in now.items():
        label = f"sim_bridge_node ({name})"
        if count <= before.get(name, 0) and label not in report.crashes and label not in report.stalls:
            report.stalls.append(label)
    return now
