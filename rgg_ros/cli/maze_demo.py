"""``rgg demo`` on a Maze2D map: planner_node and sim_bridge_node over DDS, a plan per episode
followed by the waypoint controller, the episodes' scores, a summary, a picture of the executed
trajectories with their plans coloured by attribution, and the bag."""
from __future__ import annotations

import statistics
import time
from pathlib import Path

from rgg_ros.cli.demo_common import DEFAULT_EPISODES, read_back_bag, run_demo, say


def run_maze_demo(args, domain) -> int:
    from rgg_ros.bundle import bundle_hash
    from rgg_ros.harness.closed_loop import ClosedLoopConfig
    from rgg_ros.planner_config import PlannerConfig, SamplerConfig
    from rgg_ros.planner_factory import available_methods

    defaults = PlannerConfig()
    args.method = args.method or defaults.method
    args.episodes = DEFAULT_EPISODES if args.episodes is None else args.episodes
    args.sampler = args.sampler or defaults.sampler.sampler
    args.n_steps = defaults.sampler.n_steps if args.n_steps is None else args.n_steps
    if args.episodes < 1:
        raise ValueError("--episodes must be at least 1")
    bundle = args.bundle or args.env
    methods = available_methods(bundle)          # BundleError (a ValueError) if it is missing
    method = args.method
    if method not in methods:   # refused here, before any process starts
        raise ValueError(f"method {method!r} is not available for bundle {bundle}; available: {', '.join(methods)}")
    SamplerConfig(args.sampler, args.n_steps)   # refused here if the pair is invalid
    say(f"rgg demo: {args.env}{' Multi2D' if args.multi_task else ''}, bundle {bundle} "
        f"(sha256 {bundle_hash(bundle)[:12]}), method {method} (available: {', '.join(methods)}), "
        f"{args.episodes} episode(s), seed {args.seed}")
    if args.sampler == "ddim" and args.n_steps:
        say(f"sampler: DDIM with {args.n_steps} steps, for speed (the paper's DDPM walks every diffusion "
            f"step; `rgg bench plan` compares the two)")
    cfg = ClosedLoopConfig(env=args.env, bundle=bundle, method=method, episodes=args.episodes, seed=args.seed,
                           multi_task=args.multi_task, sampler=args.sampler, n_steps=args.n_steps,
                           domain_id=args.domain_id, out_dir=Path(args.out))
    return run_demo(cfg, _episode_printer(args.episodes), _summarize, _report_bag)



def _episode_printer(episodes: int):
    from rgg_ros.interface.topics import PlanKeys

    t0 = time.monotonic()

    def on_episode(e: dict, plan: dict | None) -> None:
        plan = plan or {}
        say(f"episode {e['episode'] + 1}/{episodes} (seed {e['seed']}): score {e['normalized_score']:.1f} "
            f"(return {e['episode_return']:.0f}), {'goal reached' if e['success'] else 'goal NOT reached'}, "
            f"{'wall contact' if e['wall_contact'] else 'no wall contact'}; plan {plan.get(PlanKeys.LATENCY_MS, '?')} ms, "
            f"predicted gap {plan.get(PlanKeys.PREDICTED_GAP, '?')} [{time.monotonic() - t0:.1f} s]")
    return on_episode


def _summarize(result) -> None:
    from rgg_ros.interface.topics import PlanKeys
    from sim_bridge.controllers.rollout import mean_se

    episodes = result.episodes
    if not episodes:
        return
    m, se = mean_se([e["normalized_score"] for e in episodes])
    latencies = [float(s[PlanKeys.LATENCY_MS]) for s in result.plan_statuses if PlanKeys.LATENCY_MS in s]
    say(f"summary: score {m:.1f} +- {se:.1f} over {len(episodes)} episode(s), success "
        f"{sum(e['success'] for e in episodes)}/{len(episodes)}, wall contacts "
        f"{sum(e['wall_contact'] for e in episodes)}/{len(episodes)}"
        + (f", plan latency median {statistics.median(latencies):.1f} ms" if latencies else "")
        + f" ({result.wall_s:.1f} s in all, planner start-up {result.planner_startup_s:.1f} s)")


def _report_bag(result, cfg) -> bool:
    """Read the bag back (it must be usable), say what it holds and draw the episodes from it."""
    from rgg_ros.bags.figures import draw_episodes
    from rgg_ros.bags.reader import read_bag
    from rgg_ros.interface.topics import ODOM, ODOM_RECORD_EVERY

    contents = read_back_bag(result.bag_path, read_bag)
    if contents is None:
        return False
    counts = ", ".join(f"{t} {n}" for t, n in contents.counts.items())
    say(f"bag {result.bag_path}: {counts} (odom: every {ODOM_RECORD_EVERY}th of "
        f"{result.received.get(ODOM.name, 0)} messages)")
    if contents.episodes:
        colored = any(p.attribution is not None and p.attribution.any() for p in contents.plans)
        title = (f"{cfg.method} on {cfg.env}: executed (grey), plans coloured by attribution"
                 + ("" if colored else f" (unavailable for method {cfg.method}: plans in blue)"))
        say(f"picture {draw_episodes(contents, cfg.env, cfg.out_dir / f'{cfg.env}-demo.png', title=title)}")
    say(f"report: rgg bag-report {result.bag_path}")
    return True
