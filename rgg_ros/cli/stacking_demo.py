"""`rgg demo --env kuka-stacking` (or kuka-stacking-conditional): one block-stacking episode over
DDS, headless.

planner_node serves the bundle's domain planner (Diffuser, DDIM-8) and sim_bridge_node runs the
Kuka iiwa and four blocks in PyBullet, plan by plan: the state goes to the planner, its plan (32
knots at stride 4) comes back and is executed whole (128 control steps), then the next; three
plans make the episode. Prints the score (tower height, or correct pairs of the goal order, over
3, in percent), the plans and their latency; records every state and plan in a bag and draws a
filmstrip of the episode from PyBullet's TinyRenderer with each plan's end-effector path projected
into the frames, coloured by attribution.
"""
from __future__ import annotations

import statistics
from pathlib import Path

from rgg_ros.cli.demo_cmd import read_back_bag, run_demo, say

DEFAULT_STACKING_EPISODES = 1
EPISODE_STEPS = 384
# A plan after the first may take seconds on a loaded CPU (the first waits plan_timeout, 60 s):
# the simulator waits as long for every plan before it holds the arm still.
PLAN_WAIT_S = 60.0


def run_stacking_demo(args, domain) -> int:
    from rgg_ros.bundle import bundle_hash
    from rgg_ros.harness.closed_loop import ClosedLoopConfig
    from rgg_ros.interface.topics import STACKING_RECORDED_TOPICS
    from rgg_ros.methods import available_methods
    from rgg_ros.planner_config import SamplerConfig

    episodes = DEFAULT_STACKING_EPISODES if args.episodes is None else args.episodes
    if episodes < 1:
        raise ValueError("--episodes must be at least 1")
    if not 0 <= args.max_steps <= EPISODE_STEPS:
        raise ValueError(f"--max-steps must be in [0, {EPISODE_STEPS}] (0: the episode), got {args.max_steps}")
    bundle = args.bundle or args.env
    defaults = domain.planner_defaults()
    methods = available_methods(bundle)          # BundleError (a ValueError) if it is missing
    method = args.method or defaults.method
    if method not in methods:
        raise ValueError(f"method {method!r} is not available for bundle {bundle}; available: {', '.join(methods)}")
    sampler = args.sampler or defaults.sampler.sampler
    n_steps = defaults.sampler.n_steps if args.n_steps is None else args.n_steps
    SamplerConfig(sampler, n_steps)              # refused here if the pair is invalid
    steps = args.max_steps or f"{EPISODE_STEPS} (three plans of 128)"
    say(f"rgg demo: {args.env}, bundle {bundle} (sha256 {bundle_hash(bundle)[:12]}), method {method} "
        f"(available: {', '.join(methods)}), sampler {sampler}-{n_steps}, {episodes} episode(s) of {steps} "
        f"control steps, seed {args.seed}; each plan executed whole, then the next planned from where it left")
    cfg = ClosedLoopConfig(env=args.env, bundle=bundle, method=method, episodes=episodes, seed=args.seed,
                           sampler=sampler, n_steps=n_steps, domain_id=args.domain_id, out_dir=Path(args.out),
                           closed_loop=True, max_steps=args.max_steps, topics=STACKING_RECORDED_TOPICS,
                           sim_params={"step_timeout": PLAN_WAIT_S})
    return run_demo(cfg, _episode_printer(episodes), _summarize, _report_bag)


def _episode_printer(episodes: int):
    def on_episode(e: dict, plan: dict | None) -> None:
        if e["env"].endswith("-conditional"):
            what = f"{e['correct_pairs']} of 3 pairs of the goal order {e['goal_order']} stacked"
        else:
            what = f"tower height {e['tower_height']} of 3"
        say(f"episode {e['episode'] + 1}/{episodes} (seed {e['seed']}): score {e['normalized_score']:.1f} ({what}), "
            f"{e['steps']} steps; {e['plans_applied']} plans executed, {e['held_plans']} held (no plan in time), "
            f"{e['refused_plans']} refused, {e['clipped_targets']} joint targets clipped"
            + ("; ended at a state the planner refused (see plan_result)" if e.get("planner_refused") else ""))
    return on_episode


def _summarize(result) -> None:
    from rgg_ros.interface.topics import PlanKeys

    planned = [s for s in result.plan_statuses if s.get(PlanKeys.RESULT) == "NONE"]
    latency = [float(s[PlanKeys.LATENCY_MS]) for s in planned if PlanKeys.LATENCY_MS in s]
    if latency:
        say(f"plans: {len(planned)} of {len(result.plan_statuses)} requests planned; planner time per plan median "
            f"{statistics.median(latency):.1f} ms")
    steps = sum(e["steps"] for e in result.episodes)
    if steps:
        say(f"{steps} control steps in {result.wall_s:.1f} s in all (planner start-up "
            f"{result.planner_startup_s:.1f} s)")


def _report_bag(result, cfg) -> bool:
    """Read the bag back (it must be usable), say what it holds and draw the episode from it."""
    from rgg_ros.bags.stacking_figures import draw_stacking_episode
    from rgg_ros.bags.stacking_reader import read_stacking_bag

    bag = read_back_bag(result.bag_path, read_stacking_bag)
    if bag is None:
        return False
    say(f"bag {result.bag_path}: " + ", ".join(f"{t} {n}" for t, n in sorted(bag.counts.items())))
    score = f", score {bag.episodes[0]['normalized_score']:.1f}" if bag.episodes else ""
    try:
        picture, colour_by = draw_stacking_episode(
            bag, Path(cfg.out_dir) / f"{cfg.env}-demo.png",
            title=f"{cfg.method} on {cfg.env}{score}: planned end effector per plan, executed (black)")
    except ValueError as e:
        say(f"FAILED: no picture: {e}")
        return False
    say(f"picture {picture} (plans coloured by {colour_by})")
    return True
