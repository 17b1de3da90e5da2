"""`rgg demo --env hopper-medium`: one locomotion episode over DDS, headless.

planner_node serves the bundle's domain planner (value-guided Diffuser, DDIM-5, 8 candidates for
the shipped hopper-medium) and sim_bridge_node steps the body in lockstep: each control step's
state goes to the planner, its plan comes back, the first planned action is applied. Prints each
episode's return, normalized score, steps and whether it fell, the plan latency; records every
state and plan in a bag and draws a filmstrip of the episode above plans against execution.
"""
from __future__ import annotations

import statistics
from pathlib import Path

from rgg_ros.cli.demo_common import (DEFAULT_LOCOMOTION_EPISODES, lockstep_choice, report_lockstep_bag, run_demo, say,
                                     say_mean_score)


def run_locomotion_demo(args, domain) -> int:
    from rgg_ros.bundle import bundle_hash
    from rgg_ros.harness.closed_loop import ClosedLoopConfig

    c = lockstep_choice(args, domain, DEFAULT_LOCOMOTION_EPISODES, max_steps=1000, zero_steps="the time limit")
    state_input = getattr(args, "state_input", "observation")   # callers that build args by hand leave it out
    steps = args.max_steps or "1000 (the time limit)"
    say(f"rgg demo: {args.env}, bundle {c.bundle} (sha256 {bundle_hash(c.bundle)[:12]}), method {c.method} "
        f"(available: {', '.join(c.methods)}), sampler {c.sampler}-{c.n_steps}, {c.episodes} episode(s) "
        f"of at most {steps} steps, seed {args.seed}; a plan per control step from {state_input}, "
        f"the first planned action executed")
    cfg = ClosedLoopConfig(env=args.env, bundle=c.bundle, method=c.method, episodes=c.episodes, seed=args.seed,
                           sampler=c.sampler, n_steps=c.n_steps, domain_id=args.domain_id, out_dir=Path(args.out),
                           closed_loop=True, max_steps=args.max_steps,
                           planner_params={"state_input": state_input})
    return run_demo(cfg, _episode_printer(c.episodes), _summarize, _report_bag)


def _episode_printer(episodes: int):
    def on_episode(e: dict, plan: dict | None) -> None:
        say(f"episode {e['episode'] + 1}/{episodes} (seed {e['seed']}): return {e['episode_return']:.1f}, "
            f"normalized score {e['normalized_score']:.1f}, {e['steps']} steps, "
            f"{'fell' if e['fell'] else 'did not fall'}; {e['plans_applied']} plans applied, "
            f"{e['zero_actions']} zero actions (no plan in time), {e['clipped_actions']} actions clipped")
    return on_episode


def _summarize(result) -> None:
    from rgg_ros.interface.topics import PlanKeys

    planned = [s for s in result.plan_statuses if s.get(PlanKeys.RESULT) == "NONE"]
    latency = [float(s[PlanKeys.LATENCY_MS]) for s in planned if PlanKeys.LATENCY_MS in s]
    request = [float(s[PlanKeys.REQUEST_LATENCY_MS]) for s in planned if PlanKeys.REQUEST_LATENCY_MS in s]
    say_mean_score(result.episodes)
    steps = sum(e["steps"] for e in result.episodes)
    if latency:
        say(f"plans: {len(planned)} of {len(result.plan_statuses)} requests planned; planner time per plan median "
            f"{statistics.median(latency):.1f} ms, state received to plan published median "
            f"{statistics.median(request):.1f} ms (p95 {_percentile(request, 95):.1f} ms)")
    if steps:
        say(f"{steps} control steps in {result.wall_s:.1f} s in all (planner start-up "
            f"{result.planner_startup_s:.1f} s)")


def _percentile(values, q: float) -> float:
    import numpy as np

    return float(np.percentile(values, q)) if values else float("nan")


def _report_bag(result, cfg) -> bool:
    """Read the bag back (it must be usable), say what it holds and draw the episode from it."""
    from rgg_ros.bags.locomotion_figures import draw_locomotion_episode
    from rgg_ros.bags.locomotion_reader import read_locomotion_bag

    robot = cfg.env.partition("-")[0]
    return report_lockstep_bag(result, read_locomotion_bag, lambda bag: draw_locomotion_episode(
        bag, robot, Path(cfg.out_dir) / f"{cfg.env}-demo.png",
        title=f"{cfg.method} on {cfg.env}: executed (black), every 10th plan"))
