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

from rgg_ros.cli.demo_cmd import DEFAULT_LOCOMOTION_EPISODES, read_back_bag, run_demo, say


def run_locomotion_demo(args, domain) -> int:
    from rgg_ros.bundle import bundle_hash
    from rgg_ros.harness.closed_loop import ClosedLoopConfig
    from rgg_ros.methods import available_methods
    from rgg_ros.planner_config import SamplerConfig

    episodes = DEFAULT_LOCOMOTION_EPISODES if args.episodes is None else args.episodes
    if episodes < 1:
        raise ValueError("--episodes must be at least 1")
    if not 0 <= args.max_steps <= 1000:
        raise ValueError(f"--max-steps must be in [0, 1000] (0: the time limit), got {args.max_steps}")
    bundle = args.bundle or args.env
    defaults = domain.planner_defaults()
    methods = available_methods(bundle)          # BundleError (a ValueError) if it is missing
    method = args.method or defaults.method
    if method not in methods:
        raise ValueError(f"method {method!r} is not available for bundle {bundle}; available: {', '.join(methods)}")
    sampler = args.sampler or defaults.sampler.sampler
    n_steps = defaults.sampler.n_steps if args.n_steps is None else args.n_steps
    SamplerConfig(sampler, n_steps)              # refused here if the pair is invalid
    steps = args.max_steps or "1000 (the time limit)"
    say(f"rgg demo: {args.env}, bundle {bundle} (sha256 {bundle_hash(bundle)[:12]}), method {method} "
        f"(available: {', '.join(methods)}), sampler {sampler}-{n_steps}, {episodes} episode(s) of at most {steps} "
        f"steps, seed {args.seed}; a plan per control step, the first planned action executed")
    cfg = ClosedLoopConfig(env=args.env, bundle=bundle, method=method, episodes=episodes, seed=args.seed,
                           sampler=sampler, n_steps=n_steps, domain_id=args.domain_id, out_dir=Path(args.out),
                           closed_loop=True, max_steps=args.max_steps)
    return run_demo(cfg, _episode_printer(episodes), _summarize, _report_bag)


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

    bag = read_back_bag(result.bag_path, read_locomotion_bag)
    if bag is None:
        return False
    say(f"bag {result.bag_path}: " + ", ".join(f"{t} {n}" for t, n in sorted(bag.counts.items())))
    robot = cfg.env.partition("-")[0]
    try:
        picture, colour_by = draw_locomotion_episode(
            bag, robot, Path(cfg.out_dir) / f"{cfg.env}-demo.png",
            title=f"{cfg.method} on {cfg.env}: executed (black), every 10th plan")
    except ValueError as e:
        say(f"FAILED: no picture: {e}")
        return False
    say(f"picture {picture} (plans coloured by {colour_by})")
    return True
