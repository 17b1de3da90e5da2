"""``rgg research train-discriminator``: the discriminator-guidance (DG) baseline's classifier.

A classifier with the gap predictor's architecture, real dataset windows against generated plans
(a folder written by `rgg label`); its bundle ``<bundle>-dg`` serves `rgg eval --planner dg` and the
discriminator row of `rgg research selection`.
"""
from __future__ import annotations

from pathlib import Path

from rgg_ros.cli.dataset_source import add_dataset_arguments, ensure_dataset
from rgg_ros.planner_factory import load_planner

HELP = "train the discriminator-guidance baseline (real windows vs plans)"
CHECKPOINT_EVERY = 500


def add_arguments(p) -> None:
    p.add_argument("--bundle", required=True)
    p.add_argument("--labels", required=True, help="generated plans: a folder written by `rgg label`")
    add_dataset_arguments(p, "real windows")
    p.add_argument("--run-dir")
    p.add_argument("--bundle-out", help="default <bundle>-dg")
    p.add_argument("--steps", type=int, default=4_000)
    p.add_argument("--batch-size", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--no-progress", action="store_true")


def run(args) -> int:
    import torch

    from rgg_ros.research.discriminator_guidance import train_discriminator
    from rgg_ros.training.trainer import TrainConfig

    torch.set_num_threads(args.threads)
    planner = load_planner(args.bundle)
    data = ensure_dataset(planner.config.env, args.data, args.data_steps, progress=not args.no_progress)
    run_dir = Path(args.run_dir or f"runs/{Path(args.bundle).name}-dg")
    out = Path(args.bundle_out or f"{str(args.bundle).rstrip('/')}-dg")
    cfg = TrainConfig(steps=args.steps, batch_size=args.batch_size, seed=args.seed, checkpoint_every=CHECKPOINT_EVERY)
    result, bundle = train_discriminator(planner, args.labels, data, cfg, run_dir, out,
                                         progress=not args.no_progress, resume=args.resume)
    print(f"step {result.step}/{cfg.steps}, loss {result.final_loss:.4f}; "
          + (f"bundle written to {bundle}" if bundle else f"stopped early: rerun with --resume ({run_dir})"))
    return 0
