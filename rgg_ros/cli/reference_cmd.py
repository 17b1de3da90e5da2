"""Measure our own reference returns: the random policy and the expert controller, per maze.

The expert here is the data collector's shortest-path PD controller without action noise,
driving straight to the episode's goal. Scores are D4RL-normalized (x 100) and raw returns.
"""
from __future__ import annotations

import json

HELP = "reference returns of the random policy and the expert controller"


def add_arguments(p) -> None:
    p.add_argument("--env", action="append", help="maze (repeatable; default: all three)")
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0, help="first episode seed")
    p.add_argument("--multi-task", action="store_true", help="Multi2D: a random goal per episode")
    p.add_argument("--out", help="write the table as JSON here")
    p.add_argument("--update-package", action="store_true",
                   help="also store it in sim_bridge/envs/reference_returns.json (used for own_score)")


def run(args) -> int:
    from tqdm import tqdm

    from sim_bridge.controllers.expert import ExpertConfig, ShortestPathExpert
    from sim_bridge.controllers.rollout import mean_se, random_policy, run_episode
    from sim_bridge.envs.maze2d import Maze2DEnv
    from rgg_ros.tasks.maze_maps import MAZE_SPECS

    names = args.env or list(MAZE_SPECS)
    table = {}
    for name in names:
        env = Maze2DEnv(name, multi_task=args.multi_task)
        expert = ShortestPathExpert(env.geometry, ExpertConfig(action_noise=0.0))
        row = {}
        for label, policy in (("random", random_policy), ("expert", lambda o, g, r: expert.act(o, g))):
            results = [run_episode(env, policy, args.seed + i)
                       for i in tqdm(range(args.episodes), desc=f"{name} {label}", leave=False)]
            ret_m, ret_se = mean_se([r.episode_return for r in results])
            sc_m, sc_se = mean_se([r.normalized_score for r in results])
            row[label] = {"return": {"mean": ret_m, "se": ret_se}, "score": {"mean": sc_m, "se": sc_se},
                          "success_rate": sum(r.success for r in results) / len(results),
                          "collision_rate": sum(r.wall_contact for r in results) / len(results)}
        row["d4rl"] = {"random": env.spec.d4rl_random_score, "expert": env.spec.d4rl_expert_score}
        table[name] = row
        print(f"{name:14s} random {row['random']['return']['mean']:7.1f} +- {row['random']['return']['se']:.1f}"
              f"   expert {row['expert']['return']['mean']:7.1f} +- {row['expert']['return']['se']:.1f}"
              f" (score {row['expert']['score']['mean']:.1f}, success {100 * row['expert']['success_rate']:.0f}%)"
              f"   D4RL refs {env.spec.d4rl_random_score} / {env.spec.d4rl_expert_score}")
        env.close()
    record = {"episodes": args.episodes, "seed": args.seed, "multi_task": args.multi_task, "table": table}
    if args.out:
        with open(args.out, "w") as f:
            json.dump(record, f, indent=2)
    if args.update_package:
        from rgg_ros.domains.maze2d import REFERENCE_FILE

        stored = json.loads(REFERENCE_FILE.read_text()) if REFERENCE_FILE.is_file() else {}
        mode = stored.setdefault("multi2d" if args.multi_task else "single", {})
        mode.update(table)
        stored["command"] = "rgg reference --episodes N [--multi-task] --update-package"
        stored.setdefault("episodes", {})["multi2d" if args.multi_task else "single"] = args.episodes
        REFERENCE_FILE.write_text(json.dumps(stored, indent=2) + "\n")
        print(f"updated {REFERENCE_FILE}")
    return 0
