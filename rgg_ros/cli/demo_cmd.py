"""``rgg demo``: the headless closed loop, end to end: planner_node and sim_bridge_node as separate
processes talking over DDS on their own ROS domain, the episodes' scores as they finish, a summary,
a picture and a rosbag2 bag. This module holds the flags and hands the run to the env's family's
demo (``rgg_ros.families``): Maze2D (``rgg_ros.cli.maze_demo``: plan, plan_attribution, odom every
10th message, goal_pose, /diagnostics and episode recorded; PlannerConfig's defaults, gap-rank with
DDIM in 8 steps, the same Maze2D-Large score as the paper's full DDPM at a tenth of the time;
--sampler ddpm --n-steps 0 is the paper's), locomotion (``--env hopper-medium``: one episode in
lockstep with a plan per control step, ``rgg_ros.cli.locomotion_demo``) and block stacking
(``--env kuka-stacking``: one episode of three plans, each executed whole, ``rgg_ros.cli.stacking_demo``).
"""
from __future__ import annotations

from rgg_ros.cli.demo_common import DEFAULT_EPISODES, DEFAULT_LOCOMOTION_EPISODES

HELP = "run the headless closed loop (planner node + simulator node over DDS), record a bag"
DEFAULT_ENV = "maze2d-large"


def add_arguments(p) -> None:
    from rgg_ros.harness.closed_loop import DEMO_DOMAIN_ID
    from rgg_ros.planner_config import SAMPLERS, PlannerConfig

    DEFAULTS = PlannerConfig()
    p.add_argument("--env", default=DEFAULT_ENV)
    p.add_argument("--bundle", help="bundle name or path (default: the shipped bundle of --env)")
    p.add_argument("--method", default=None, help=f"a method the node serves (default {DEFAULTS.method}; "
                                                  f"locomotion: the domain's, value-guided diffuser)")
    p.add_argument("--episodes", type=int, default=None,
                   help=f"episodes (default {DEFAULT_EPISODES}; locomotion: {DEFAULT_LOCOMOTION_EPISODES})")
    p.add_argument("--max-steps", type=int, default=0,
                   help="locomotion: steps per episode (default 0: the time limit, 1000); stacking: control "
                        "steps (default 0: the episode, 384)")
    p.add_argument("--seed", type=int, default=0, help="episode i uses seed + i, as rgg eval")
    p.add_argument("--multi-task", action="store_true", help="Multi2D: a random goal per episode")
    p.add_argument("--sampler", default=None, choices=SAMPLERS,
                   help=f"default {DEFAULTS.sampler.sampler} (locomotion: the domain's)")
    p.add_argument("--n-steps", type=int, default=None,
                   help=f"ddim steps (0: all; default {DEFAULTS.sampler.n_steps}; locomotion: the domain's)")
    p.add_argument("--state-input", choices=("observation", "joint_states"), default="observation",
                   help="locomotion: the planner reads the labelled observation (default: rgg eval's episodes "
                        "exactly) or the bridge's joint_states, as from a robot driver (stacking: always joint_states)")
    p.add_argument("--domain-id", type=int, default=DEMO_DOMAIN_ID, help="ROS_DOMAIN_ID of the demo's nodes")
    p.add_argument("--out", default="out/demo", help="folder for the bag, the PNG and the node logs")


def run(args) -> int:
    from rgg_ros.domains import domain_for
    from rgg_ros.families import family_part

    domain = domain_for(args.env)
    return family_part(domain.family, "demo")(args, domain)   # rgg_ros.families names each family's demo
