"""Train a model: ``rgg train diffuser --env maze2d-large ...``.

Checkpoints atomically every --checkpoint-every steps into --run-dir; --resume continues exactly
where a run stopped; --time-budget-min stops cleanly (checkpoint written) when time runs out, and a
later --resume finishes the run. The bundle (EMA weights) is written when the run reaches --steps.
"""
from __future__ import annotations

import shlex
import sys
from pathlib import Path

from rgg_ros.cli.dataset_source import add_dataset_arguments, ensure_dataset

HELP = "train a Diffuser model (checkpointed, resumable)"

# Diffuser's Maze2D planning horizons (simulator steps).
DIFFUSER_HORIZON = {"maze2d-umaze": 128, "maze2d-medium": 256, "maze2d-large": 384}


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="what", required=True)
    d = sub.add_parser("diffuser", help="the diffusion planner")
    d.add_argument("--env", required=True)
    add_dataset_arguments(d, "training windows")
    d.add_argument("--run-dir", help="checkpoint folder (default runs/<env>)")
    d.add_argument("--bundle-out", help="bundle folder written at the end (default <run-dir>/bundle)")
    d.add_argument("--steps", type=int, default=20_000)
    d.add_argument("--batch-size", type=int, default=64)
    d.add_argument("--lr", type=float, default=2e-4)
    d.add_argument("--horizon", type=int, help="simulator steps per plan (default: Diffuser's)")
    d.add_argument("--stride", type=int, default=4, help="plan every k-th state (1 = Diffuser)")
    d.add_argument("--n-timesteps", type=int, default=64, help="diffusion steps T")
    d.add_argument("--dim", type=int, default=32)
    d.add_argument("--dim-mults", default="1,2,4")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--checkpoint-every", type=int, default=500)
    d.add_argument("--time-budget-min", type=float, help="stop (checkpointed) after this many minutes")
    d.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    d.add_argument("--resume", action="store_true")
    d.add_argument("--no-progress", action="store_true")

    e = sub.add_parser("export", help="write a bundle from a diffuser run's latest checkpoint")
    e.add_argument("--run-dir", required=True)
    e.add_argument("--out", required=True)

    add_gap_predictor_arguments(sub.add_parser("gap-predictor", help="the gap predictor of a diffusion bundle"))


# the product's gap-predictor targets; `rgg research train-gap-predictor` adds the study's
GAP_TARGETS = ("gap", "task_relative")


def add_gap_predictor_arguments(g, targets: tuple[str, ...] = GAP_TARGETS) -> None:
    g.add_argument("--bundle", required=True, help="the diffusion bundle it belongs to")
    g.add_argument("--labels", required=True, nargs="+",
                   help="folder(s) written by `rgg label` (several: joined, e.g. unguided + guided plans)")
    g.add_argument("--run-dir", help="checkpoint folder (default runs/<bundle>-gap)")
    g.add_argument("--bundle-out", help="bundle folder written at the end (default <run-dir>/bundle)")
    g.add_argument("--steps", type=int, default=10_000)
    g.add_argument("--batch-size", type=int, default=32)
    g.add_argument("--lr", type=float, default=2e-4)
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--no-balance", action="store_true", help="plain uniform batches (no low/high gap split)")
    g.add_argument("--target", default="gap", choices=targets,
                   help="regress the gap (paper) or the gap minus its task's mean (needs --candidates-per-task > 1)")
    g.add_argument("--checkpoint-every", type=int, default=500)
    g.add_argument("--time-budget-min", type=float)
    g.add_argument("--threads", type=int, default=0)
    g.add_argument("--resume", action="store_true")
    g.add_argument("--no-progress", action="store_true")

def run(args) -> int:
    from rgg_ros.training.arguments import check_train_arguments

    check_train_arguments(args)
    if args.what == "gap-predictor":
        return run_gap_predictor(args)
    if args.what == "export":
        from rgg_ros.training.train_diffuser import export_checkpoint_bundle

        print(f"bundle written to {export_checkpoint_bundle(args.run_dir, args.out)}")
        return 0
    import torch

    from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
    from rgg_ros.diffusion.unet import UNetConfig
    from rgg_ros.model_config import DiffuserConfig
    from rgg_ros.training.train_diffuser import train_diffuser
    from rgg_ros.training.trainer import TrainConfig

    if args.threads:
        torch.set_num_threads(args.threads)
    data = ensure_dataset(args.env, args.data, args.data_steps, progress=not args.no_progress)
    horizon = args.horizon or DIFFUSER_HORIZON.get(args.env)
    if horizon is None:
        raise ValueError(f"no default horizon for {args.env}; pass --horizon")
    model_cfg = DiffuserConfig(
        env=args.env, horizon=horizon, stride=args.stride,
        unet=UNetConfig(dim=args.dim, dim_mults=tuple(int(m) for m in args.dim_mults.split(","))),
        diffusion=DiffusionConfig(n_timesteps=args.n_timesteps),
    )
    train_cfg = TrainConfig(steps=args.steps, batch_size=args.batch_size, learning_rate=args.lr,
                            checkpoint_every=args.checkpoint_every, seed=args.seed)
    run_dir = Path(args.run_dir or f"runs/{args.env}")
    bundle_out = Path(args.bundle_out) if args.bundle_out else run_dir / "bundle"
    command = "rgg " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[0].endswith("rgg") else None
    result, bundle = train_diffuser(
        data, model_cfg, train_cfg, run_dir, bundle_out, resume=args.resume,
        time_budget_s=None if args.time_budget_min is None else 60.0 * args.time_budget_min,
        progress=not args.no_progress, command=command)
    print(f"step {result.step}/{train_cfg.steps}, loss {result.final_loss:.5f}, {result.seconds / 60:.1f} min")
    if bundle:
        print(f"bundle written to {bundle}")
    else:
        print(f"stopped before the end: continue with the same command plus --resume ({run_dir})")
    return 0


def run_gap_predictor(args, low_t_fraction: float = 0.0, train_backbone: bool = False) -> int:
    """Train a gap predictor; the keyword arguments are the study's deviations (paper: 0, frozen)."""
    import torch

    from rgg_ros.guidance.gap_predictor import GapPredictorConfig
    from rgg_ros.planner import Planner
    from rgg_ros.training.train_gap_predictor import train_gap_predictor
    from rgg_ros.training.trainer import TrainConfig

    if args.threads:
        torch.set_num_threads(args.threads)
    planner = Planner.from_bundle(args.bundle)
    run_dir = Path(args.run_dir or f"runs/{Path(args.bundle).name}-gap")
    bundle_out = Path(args.bundle_out) if args.bundle_out else run_dir / "bundle"
    cfg = TrainConfig(steps=args.steps, batch_size=args.batch_size, learning_rate=args.lr,
                      checkpoint_every=args.checkpoint_every, seed=args.seed)
    command = "rgg " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[0].endswith("rgg") else None
    result, bundle, metrics = train_gap_predictor(
        planner, args.labels, cfg, run_dir, bundle_out, balanced=not args.no_balance, resume=args.resume,
        time_budget_s=None if args.time_budget_min is None else 60.0 * args.time_budget_min,
        progress=not args.no_progress, command=command, target=args.target,
        cfg=GapPredictorConfig(train_backbone=train_backbone), low_t_fraction=low_t_fraction)
    print(f"step {result.step}/{cfg.steps}, loss {result.final_loss:.5f}, {result.seconds / 60:.1f} min; "
          f"held-out fit {metrics}")
    print(f"bundle written to {bundle}" if bundle else f"stopped early: rerun with --resume ({run_dir})")
    return 0

