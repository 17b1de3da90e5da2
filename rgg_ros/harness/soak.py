"""``rgg bench soak``: one planner_node process serves ``plans`` consecutive valid requests from a
client in this process, over DDS on a ROS domain of its own, while its resident memory is sampled.

Maze2D requests are seeded start/goal pairs of the domain's own episodes (``node_bench.request_pairs``),
sent as GetPlan calls or odometry + ``goal_pose``; a closed-loop task's are its episodes' start
states, labelled, on ``observation``. Every request must get exactly one result, coded NONE, and a
plan that is finite and starts at its start (closed loop: torques within the action bounds too).
The node's VmRSS is read from /proc after the warm-up plans, every ``rss_every`` plans and at the
end; its growth after the warm-up must stay within ``rss_growth_bound_mb``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from rgg_ros.domains import domain_for
from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
from rgg_ros.harness.node_bench import STARTUP_TIMEOUT_S, request_pairs
from rgg_ros.harness.proc_status import rss_mb
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import wait_for_subscribers, wait_until_active
from rgg_ros.harness.soak_client import Received, SoakClient, SoakRequest
from rgg_ros.harness.soak_plan_check import plan_problem
from rgg_ros.harness.soak_report import RSS_GROWTH_BOUND_MB, SoakReport
from rgg_ros.interface import messages as cv
from rgg_ros.interface import topics as itf

SOAK_DOMAIN_ID = 76            # the demo uses 77, `rgg bench node` 78, the fuzz 79
REQUEST_TIMEOUT_S = 60.0       # a plan's result (and its plan) must come within this
SETTLE_S = 1.0                 # after the last plan: time for a late duplicate result to arrive


@dataclass(frozen=True)
class SoakConfig:
    env: str
    node_params: dict              # planner_node's parameters (bundle, method, sampler, ...)
    plans: int = 2000
    warmup: int = 100              # plans before the first RSS sample, left out of the latencies
    rss_every: int = 100
    request_kind: str = "get_plan"  # Maze2D: get_plan | goal_pose; closed loop: observation (forced)
    seed: int = 0
    domain_id: int = SOAK_DOMAIN_ID
    rss_growth_bound_mb: float = RSS_GROWTH_BOUND_MB
    out_dir: str = "out/bench-soak"
    progress: bool = True

    def __post_init__(self):
        if not 1 <= self.warmup < self.plans:   # the first RSS sample is taken at the warm-up's end
            raise ValueError(f"soak of {self.plans} plans with {self.warmup} warm-up: need 1 <= warm-up < plans")
        if self.rss_every < 1:
            raise ValueError(f"rss_every {self.rss_every}: sample at least every plan count >= 1")


def soak_requests(env: str, n: int, seed: int) -> list[SoakRequest]:
    """``n`` valid requests of ``env``, seeded."""
    domain = domain_for(env)
    if not domain.closed_loop:
        return [SoakRequest(start, goal) for start, goal in request_pairs(env, n, seed)]
    tasks = domain.episode_tasks(seed, n, multi_task=True)
    return [SoakRequest(np.asarray(t.start, dtype=np.float64),
                        None if t.goal is None else np.asarray(t.goal, dtype=np.float64)) for t in tasks]


def run_soak(cfg: SoakConfig, say: Callable[[str], None] = print) -> SoakReport:
    domain = domain_for(cfg.env)
    kind = "observation" if domain.closed_loop else cfg.request_kind
    if not domain.closed_loop and kind not in ("get_plan", "goal_pose"):
        raise ValueError(f"{cfg.env} takes get_plan or goal_pose requests, not {kind!r}")
    requests = soak_requests(cfg.env, cfg.plans, cfg.seed)
    report = SoakReport(cfg.plans, kind, warmup=cfg.warmup, rss_growth_bound_mb=cfg.rss_growth_bound_mb)
    out = Path(cfg.out_dir)
    node = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE, dict(cfg.node_params), cfg.domain_id,
                       out / f"{itf.PLANNER_NODE_NAME}.log")
    t0 = time.monotonic()
    with spinning_context(cfg.domain_id) as ros, node:
        client = ros.add(SoakClient(kind, tuple(domain.layout.observations), context=ros.context))
        _start_up(client, node, kind, say)
        say(f"planner_node up (pid {node.proc.pid}); {cfg.plans} plans, {cfg.warmup} of them warm-up")
        bar = tqdm(total=cfg.plans, desc="soak", unit="plan", disable=not cfg.progress)
        try:
            for i, request in enumerate(requests):
                if not node.running:
                    break
                _one_plan(client, node, request, i, domain, report)
                bar.update(1)
                done = i + 1
                if done == cfg.warmup or (done > cfg.warmup and (done - cfg.warmup) % cfg.rss_every == 0):
                    _sample(node, done, report, say)
        finally:
            bar.close()
        time.sleep(SETTLE_S)
        counts = client.result_counts()
        report.duplicated = sum(1 for n in counts.values() if n > 1)
        for stamp, n in counts.items():
            if n > 1:
                report.note(f"request stamped {stamp}: {n} results")
        if node.running:
            if report.rss_mb and report.rss_mb[-1][0] != report.sent:
                _sample(node, report.sent, report, say)
        else:
            report.crash = f"planner_node exited with code {node.returncode} after {report.sent} requests"
            say(f"{report.crash}; its log ends:\n{node.log_tail()}")
    report.seconds = time.monotonic() - t0
    return report


def _start_up(client: SoakClient, node: NodeProcess, kind: str, say) -> None:
    if not wait_until_active(client, itf.PLANNER_NODE_NAME, STARTUP_TIMEOUT_S, alive=lambda: node.running):
        raise RuntimeError(f"planner_node did not become active; its log ends:\n{node.log_tail()}")
    if kind == "get_plan" and not client.get_plan.wait_for_service(timeout_sec=STARTUP_TIMEOUT_S):
        raise RuntimeError("planner_node's get_plan did not appear")
    # The planner reads states and goals volatile: nothing published before they matched arrives.
    pubs = [client.publisher] + ([client.odom_pub] if kind == "goal_pose" else [])
    for pub in pubs:
        if not wait_for_subscribers(pub, timeout_s=STARTUP_TIMEOUT_S):
            raise RuntimeError(f"planner_node did not subscribe to {pub.topic_name}")


def _one_plan(client: SoakClient, node: NodeProcess, request: SoakRequest, i: int, domain, report: SoakReport) -> None:
    stamp, sent, future = client.send(request)
    report.sent += 1
    # GetPlan's plan is its response; the other requests' plans come on the plan topics
    got: Received = client.wait(stamp, REQUEST_TIMEOUT_S, alive=lambda: node.running, want_plan=future is None)
    if not got.results:
        report.unanswered += 1
        report.note(f"request {i}: no result within {REQUEST_TIMEOUT_S:g} s")
        return
    report.answered += 1
    values = cv.status_values(got.results[0])
    if int(values.get(itf.PlanKeys.CODE, -1)) != itf.PlanResultCode.NONE:
        report.refused += 1
        report.note(f"request {i}: {values.get(itf.PlanKeys.RESULT, '?')}: {values.get(itf.PlanKeys.REASON, '')}")
        return
    plan = got.plan
    if future is not None:   # GetPlan: the plan the caller gets is the response's
        response = client.response(future, REQUEST_TIMEOUT_S, alive=lambda: node.running)
        plan = None if response is None else response.plan
    problem = plan_problem(plan, request, domain)
    client.forget_plan(stamp)
    if problem:
        report.wrong_plans += 1
        report.note(f"request {i}: {problem}")
    if i >= report.warmup:
        report.round_trip_ms.append(1e3 * (got.first_result_at - sent))
        if itf.PlanKeys.LATENCY_MS in values:
            report.planner_ms.append(float(values[itf.PlanKeys.LATENCY_MS]))


def _sample(node: NodeProcess, done: int, report: SoakReport, say) -> None:
    mb = rss_mb(node.proc.pid) if node.running else None
    if mb is not None:
        report.rss_mb.append((done, mb))
        say(f"RSS after {done} plans: planner_node {mb:.0f} MB")
