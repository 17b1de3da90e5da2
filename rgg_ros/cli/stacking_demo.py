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

from rgg_ros.cli.demo_common import lockstep_choice, report_lockstep_bag, run_demo, say, say_mean_score

DEFAULT_STACKING_EPISODES = 1
EPISODE_STEPS = 384
# A plan after the first may take seconds on a loaded CPU (the first waits plan_timeout, 60 s):
# the simulator waits as long for every plan before it holds the arm still.
PLAN_WAIT_S = 60.0


def run_stacking_demo(args, domain) -> int:
    from rgg_ros.bundle import bundle_hash
    from rgg_ros.harness.closed_loop import ClosedLoopConfig

    c = lockstep_choice(args, domain, DEFAULT_STACKING_EPISODES, max_steps=EPISODE_STEPS, zero_steps="the episode")
    steps = args.max_steps or f"{EPISODE_STEPS} (three plans of 128)"
    say(f"rgg demo: {args.env}, bundle {c.bundle} (sha256 {bundle_hash(c.bundle)[:12]}), method {c.method} "
        f"(available: {', '.join(c.methods)}), sampler {c.sampler}-{c.n_steps}, {c.episodes} episode(s) of {steps} "
        f"control steps, seed {args.seed}; each plan executed whole, then the next planned from where it left")
    cfg = ClosedLoopConfig(env=args.env, bundle=c.bundle, method=c.method, episodes=c.episodes, seed=args.seed,
                           sampler=c.sampler, n_steps=c.n_steps, domain_id=args.domain_id, out_dir=Path(args.out),
                           closed_loop=True, max_steps=args.max_steps,
                           sim_params={"step_timeout": PLAN_WAIT_S},
                           # the conditional task is planned with the model of the unconditional one; the
                           # planner reads the state as a robot stack publishes it (joint_states,
                           # block_poses, stacking_goal), not the observation fast path
                           planner_params={"env": args.env, "state_input": "joint_states"})
    return run_demo(cfg, _episode_printer(c.episodes), _summarize, _report_bag)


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
    say_mean_score(result.episodes)
    steps = sum(e["steps"] for e in result.episodes)
    if steps:
        say(f"{steps} control steps in {result.wall_s:.1f} s in all (planner start-up "
            f"{result.planner_startup_s:.1f} s)")


def _report_bag(result, cfg) -> bool:
    """Read the bag back (it must be usable), say what it holds and draw the episode from it."""
    from rgg_ros.bags.stacking_figures import draw_stacking_episode
    from rgg_ros.bags.stacking_reader import read_stacking_bag

    def draw(bag):
        score = f", score {bag.episodes[0]['normalized_score']:.1f}" if bag.episodes else ""
        return draw_stacking_episode(
            bag, Path(cfg.out_dir) / f"{cfg.env}-demo.png",
            title=f"{cfg.method} on {cfg.env}{score}: planned end effector per plan, executed (black)")

    return report_lockstep_bag(result, read_stacking_bag, draw)
