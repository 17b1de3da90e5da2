"""Generate an offline dataset, or train the behaviour policy a locomotion dataset is rolled out from.

- ``rgg data maze2d-large``: Maze2D with the shortest-path expert (D4RL's recipe);
- ``rgg data hopper-medium | hopper-medium-replay | hopper-medium-expert`` (and walker2d-*,
  halfcheetah-* once their policies exist): D4RL-style locomotion data from the committed
  behaviour policies in sim_bridge/policies (``--minari`` also writes a Minari dataset);
- ``rgg data kuka-stacking --demos N``: scripted Kuka block-stacking towers (PyBullet), collected in
  resumable chunks (serves kuka-stacking and kuka-stacking-conditional);
- ``rgg data policy --env hopper --steps N --time-budget-min M``: train (or resume) the SAC
  behaviour policy in runs/policy/<env>/ and publish its medium and best checkpoints.

Writes <out>/<name>.npz (D4RL key names) and <out>/<name>.json (parameters, shapes, content hash).
The same (name, steps, seed) always gives the same data.
"""
from __future__ import annotations

import math
from pathlib import Path

HELP = "generate an offline dataset (Maze2D, locomotion, stacking) or train a behaviour policy"
DEFAULT_STEPS = 1_000_000
DEFAULT_SEED = 0
DEFAULT_OUT = "data"
DEFAULT_NOISE = 0.1
POLICY_TARGET = "policy"
STACKING_TARGET = "kuka-stacking"
DEFAULT_DEMOS = 2_000
DEFAULT_POLICY_STEPS = 300_000
DEFAULT_RUNS = "runs/policy"


def add_arguments(p) -> None:
    p.add_argument("env", help="maze2d-umaze | maze2d-medium | maze2d-large | <locomotion>-medium | "
                               "<locomotion>-medium-replay | <locomotion>-medium-expert | kuka-stacking | policy "
                               "(locomotion: hopper, walker2d, halfcheetah)")
    p.add_argument("--steps", type=int, default=None,
                   help=f"dataset: simulator steps (default {DEFAULT_STEPS:,}; D4RL: 1M / 2M / 4M; for "
                        f"medium-expert, per part); policy: SAC steps in all (default {DEFAULT_POLICY_STEPS:,})")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED)
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default ./{DEFAULT_OUT})")
    p.add_argument("--noise", type=float, default=DEFAULT_NOISE,
                   help=f"Maze2D only: expert action noise std (default {DEFAULT_NOISE})")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--chunk-steps", type=int, default=None,
                   help="Maze2D / locomotion: collect in independent segments of this many steps (default: one)")
    from rgg_ros.scale.ray_chunks import add_scale_arguments

    add_scale_arguments(p)   # the segments of --chunk-steps as Ray tasks
    loco = p.add_argument_group("locomotion datasets")
    loco.add_argument("--minari", action="store_true", help="also write a Minari dataset (under --minari-dir)")
    loco.add_argument("--minari-dir", default=None,
                      help="Minari datasets folder (default $MINARI_DATASETS_PATH, else <out>/minari)")
    loco.add_argument("--policies", default=None, help="behaviour policies folder (default sim_bridge/policies)")
    loco.add_argument("--deterministic", action="store_true",
                      help="roll out the policy's mean action instead of sampling it (D4RL sampled)")
    stack = p.add_argument_group("stacking demonstrations (rgg data kuka-stacking)")
    stack.add_argument("--demos", type=int, default=None, help=f"towers to script (default {DEFAULT_DEMOS:,})")
    stack.add_argument("--chunk-demos", type=int, default=50, help="demonstrations per resumable chunk (default 50)")
    pol = p.add_argument_group("policy training (rgg data policy)")
    pol.add_argument("--env", dest="policy_env", default=None, help="hopper | walker2d | halfcheetah")
    pol.add_argument("--time-budget-min", type=float, default=None, help="stop at a checkpoint after this long")
    pol.add_argument("--run-dir", default=None, help=f"run folder (default {DEFAULT_RUNS}/<env>)")
    pol.add_argument("--eval-every", type=int, default=5_000, help="SAC steps between checkpoints (default 5,000)")
    pol.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    pol.add_argument("--publish-only", action="store_true",
                     help="train nothing: publish the run's medium and best policies and its replay buffer")
    pol.add_argument("--no-publish", action="store_true",
                     help="keep the checkpoints in the run folder; do not update <policies>/<env>-medium|best")


def generate(env: str, steps: int, seed: int, out: str | Path, noise: float = DEFAULT_NOISE,
             progress: bool = True, chunk_steps: int | None = None, runner=None) -> tuple[Path, object]:
    """Collect and save one Maze2D dataset; returns its .npz path and the collection statistics."""
    from rgg_ros.cli.data_segments import collect_maze2d_segments
    from rgg_ros.scale.ray_chunks import ChunkRunner
    from sim_bridge.controllers.expert import ExpertConfig
    from sim_bridge.data.dataset_io import save_dataset

    arrays, stats, params = collect_maze2d_segments(env, steps, seed, ExpertConfig(action_noise=noise), chunk_steps,
                                                    runner or ChunkRunner(), progress=progress)
    params["collection"] = {"steps_per_second": round(stats.steps_per_second, 1),
                            "goals_reached": stats.goals_reached, "goals_stuck": stats.goals_stuck,
                            "reach_rate": stats.reach_rate, "states_in_wall": stats.states_in_wall}
    return Path(save_dataset(out, env, arrays, params)), stats


def _check_common(args) -> None:
    if args.steps is not None and args.steps < 1:
        raise ValueError(f"--steps must be >= 1, got {args.steps}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")


def _refuse_flags(args, target: str, flags: dict[str, object]) -> None:
    """Flags that belong to another target are refused by name rather than silently ignored."""
    given = [flag for flag, default in flags.items() if getattr(args, _DEST.get(flag, flag[2:].replace("-", "_"))) != default]
    if given:
        raise ValueError(f"{', '.join(given)} do not apply to `rgg data {target}`")


_DEST = {"--env": "policy_env"}  # flags whose argparse dest is not their own name
_POLICY_FLAGS = {"--env": None, "--time-budget-min": None, "--run-dir": None, "--eval-every": 5_000,
                 "--threads": 1, "--no-publish": False,
                 "--publish-only": False}
_LOCO_FLAGS = {"--minari": False, "--minari-dir": None, "--policies": None, "--deterministic": False}


def _run_policy(args) -> int:
    from rgg_ros.behaviour.sac_training import SacRunConfig, publish_run, train_policy
    from rgg_ros.tasks.locomotion_spec import locomotion_spec

    _refuse_flags(args, POLICY_TARGET, {**{k: v for k, v in _LOCO_FLAGS.items() if k != "--policies"},
                                        "--noise": DEFAULT_NOISE})
    if args.policy_env is None:
        raise ValueError("rgg data policy needs --env (hopper | walker2d | halfcheetah)")
    locomotion_spec(args.policy_env)
    if args.time_budget_min is not None and not (math.isfinite(args.time_budget_min) and args.time_budget_min > 0):
        raise ValueError(f"--time-budget-min must be finite and positive, got {args.time_budget_min}")
    if args.threads < 1:
        raise ValueError(f"--threads must be >= 1, got {args.threads}")
    if args.eval_every < 1:
        raise ValueError(f"--eval-every must be >= 1, got {args.eval_every}")
    cfg = SacRunConfig(env=args.policy_env, total_steps=args.steps or DEFAULT_POLICY_STEPS, seed=args.seed,
                       eval_every=args.eval_every)
    run_dir = Path(args.run_dir or Path(DEFAULT_RUNS) / args.policy_env)
    policies = None if args.no_publish else Path(args.policies or _default_policies())
    if args.publish_only:
        if policies is None:
            raise ValueError("--publish-only and --no-publish contradict each other")
        published = publish_run(run_dir, policies, cfg)
        for role, r in published.items():
            a = r["assessment"]
            print(f"{policies / f'{cfg.env}-{role}'}: step {r['selected_step']:,}, return {a['return_mean']:.1f} "
                  f"+- {a['return_se']:.1f}, normalized score {a['normalized_score_mean']:.1f} (seeds 0-9)")
        return 0
    progress = train_policy(cfg, run_dir, policies, time_budget_min=args.time_budget_min, threads=args.threads,
                            progress_bar=not args.no_progress)
    last = progress.curve[-1] if progress.curve else None
    print(f"{run_dir}: {progress.steps:,} SAC steps in {progress.seconds / 60:.1f} min "
          f"({progress.steps / max(progress.seconds, 1e-9):.1f} steps/s)"
          + (f", last eval return {last['return_mean']:.1f}" if last else ""))
    return 0


def _default_policies() -> Path:
    from sim_bridge.policies import POLICIES_DIR

    return POLICIES_DIR


def run_maze(args) -> int:
    _refuse_flags(args, args.env, {**_LOCO_FLAGS, **_POLICY_FLAGS})
    from rgg_ros.cli.data_segments import runner_of

    path, stats = generate(args.env, args.steps or DEFAULT_STEPS, args.seed, args.out, args.noise,
                           progress=not args.no_progress, chunk_steps=args.chunk_steps, runner=runner_of(args))
    print(f"wrote {path} ({stats.steps:,} steps, {stats.steps_per_second:,.0f} steps/s)")
    print(f"expert: {stats.goals_reached} goals reached, {stats.goals_stuck} stuck "
          f"(reach rate {100 * stats.reach_rate:.1f}%), {stats.states_in_wall} states inside walls, "
          f"{stats.wall_contact_steps} steps touching a wall")
    return 0 if stats.states_in_wall == 0 else 1


def run_locomotion(args) -> int:
    from rgg_ros.cli.data_segments import SegmentedRollout, runner_of
    from sim_bridge.data.locomotion_datasets import generate_locomotion_dataset

    _refuse_flags(args, args.env, {**_POLICY_FLAGS, "--noise": DEFAULT_NOISE})
    result = generate_locomotion_dataset(
        args.env, steps=args.steps or DEFAULT_STEPS, seed=args.seed, out=args.out,
        policies_dir=args.policies or _default_policies(), sample=not args.deterministic,
        minari_dir=(args.minari_dir or True) if args.minari else None, progress=not args.no_progress,
        rollout=SegmentedRollout(args.chunk_steps, runner_of(args)))
    print(result.summary())
    return 0


PENDULUM_STEPS = 30_000   # enough for a small planner of the cart and pole


def run_pendulum(args) -> int:
    """``rgg data invertedpendulum-<level>``: a Minari dataset of the scripted balancing controller,
    under --minari-dir ($MINARI_DATASETS_PATH, else <out>/minari)."""
    from sim_bridge.data.minari_export import default_minari_root
    from sim_bridge.data.pendulum_minari import write_pendulum_minari

    _refuse_flags(args, args.env, {**_POLICY_FLAGS, "--noise": DEFAULT_NOISE, "--chunk-steps": None})
    root = Path(args.minari_dir) if args.minari_dir else default_minari_root(args.out)
    dataset_id, data = write_pendulum_minari(args.env.partition("-")[2], args.steps or PENDULUM_STEPS, args.seed, root)
    print(f"wrote minari:{dataset_id} under {root} ({len(data.arrays['rewards']):,} steps, {data.episodes} episodes, "
          f"mean return {data.mean_return:.1f}); train with MINARI_DATASETS_PATH={root.resolve()} "
          f"rgg train diffuser --dataset minari:{dataset_id}")
    return 0


def run_stacking(args) -> int:
    from sim_bridge.data.stacking_datasets import generate_stacking_dataset

    _refuse_flags(args, args.env, {**_LOCO_FLAGS, **_POLICY_FLAGS, "--noise": DEFAULT_NOISE, "--steps": None,
                                   "--chunk-steps": None})
    from rgg_ros.cli.data_segments import runner_of, stacking_chunk_mapper

    path, summary = generate_stacking_dataset(args.demos or DEFAULT_DEMOS, args.seed, args.out,
                                              per_chunk=args.chunk_demos, progress=not args.no_progress,
                                              map_chunks=stacking_chunk_mapper(runner_of(args), not args.no_progress))
    print(f"wrote {path} ({summary['demos']:,} demonstrations, {summary['steps']:,} steps; "
          f"{summary['full_towers']:,} full towers, mean final height {summary['mean_final_height']:.2f})")
    return 0 if summary["full_towers"] > 0 else 1


def run(args) -> int:
    _check_common(args)
    from rgg_ros.cli.data_segments import check_chunk_steps

    check_chunk_steps(args)
    if args.env != STACKING_TARGET and (args.demos is not None or args.chunk_demos != 50):
        raise ValueError("--demos and --chunk-demos apply to `rgg data kuka-stacking` only")
    if args.env == POLICY_TARGET:
        return _run_policy(args)
    from rgg_ros.families import env_part
    from rgg_ros.tasks.stacking_spec import ENVS as STACKING_ENVS

    if args.env in STACKING_ENVS and args.env != STACKING_TARGET:
        raise ValueError(f"{args.env} plans on the {STACKING_TARGET} dataset: rgg data {STACKING_TARGET}")
    return env_part(args.env, "dataset")(args)   # ValueError naming the env forms for an unknown env
