"""Train a model: ``rgg train diffuser --env maze2d-large ...``.

Checkpoints atomically every --checkpoint-every steps into --run-dir; --resume continues exactly
where a run stopped; --time-budget-min stops cleanly (checkpoint written) when time runs out, and a
later --resume finishes the run. The bundle (EMA weights) is written when the run reaches --steps.
--nproc N trains on N processes with DistributedDataParallel (gloo), --batch-size split between
them; under torchrun each process is one rank (several hosts: docs/scale-out.md). --device trains
on a GPU (cuda, cuda:N, mps; auto: the best there is; default cpu), one process.
"""
from __future__ import annotations

import shlex
import sys
from functools import partial
from pathlib import Path

from rgg_ros.cli.dataset_source import add_dataset_arguments, ensure_dataset, env_from_dataset
from rgg_ros.device import add_device_argument, call_on_device, check_processes, device_from_args, using_device

HELP = "train a Diffuser model (checkpointed, resumable)"

# Diffuser's Maze2D planning horizons (simulator steps).
DIFFUSER_HORIZON = {"maze2d-umaze": 128, "maze2d-medium": 256, "maze2d-large": 384}
# What a flag left out means for Maze2D; a domain's training_defaults() overrides these (locomotion)
MAZE_DEFAULTS = {"stride": 4, "n_timesteps": 64, "dim": 32, "dim_mults": (1, 2, 4), "batch_size": 64}


def add_arguments(p) -> None:
    sub = p.add_subparsers(dest="what", required=True)
    d = sub.add_parser("diffuser", help="the diffusion planner")
    d.add_argument("--env", help="the env to plan (default: the env of --dataset)")
    add_dataset_arguments(d, "training windows", sources=True)
    d.add_argument("--run-dir", help="checkpoint folder (default runs/<env>)")
    d.add_argument("--bundle-out", help="bundle folder written at the end (default <run-dir>/bundle)")
    d.add_argument("--steps", type=int, default=20_000)
    d.add_argument("--batch-size", type=int, help="default 64 (locomotion: 32)")
    d.add_argument("--lr", type=float, default=2e-4)
    d.add_argument("--horizon", type=int, help="simulator steps per plan (default: Diffuser's)")
    d.add_argument("--stride", type=int, help="plan every k-th state (1 = Diffuser; default 4, locomotion 1)")
    d.add_argument("--n-timesteps", type=int, help="diffusion steps T (default 64, locomotion 20)")
    d.add_argument("--dim", type=int, help="U-Net width (default 32)")
    d.add_argument("--dim-mults", help="U-Net levels (default 1,2,4; locomotion 1,2,4,8, halfcheetah 1,4,8)")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--checkpoint-every", type=int, default=500)
    d.add_argument("--time-budget-min", type=float, help="stop (checkpointed) after this many minutes")
    d.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    d.add_argument("--resume", action="store_true")
    d.add_argument("--repin-data", action="store_true",
                   help="with --resume: continue on a dataset whose hash differs from the run's (a run carried to "
                        "another machine, its data regenerated there); the run records the hash it replaces")
    d.add_argument("--init-from", metavar="BUNDLE",
                   help="continue training a diffuser bundle: a new run starts from its weights, normalizer and "
                        "step count (--steps is then the total); the model flags default to the bundle's")
    d.add_argument("--no-progress", action="store_true")
    add_nproc_argument(d)
    add_device_argument(d)

    e = sub.add_parser("export", help="write a bundle from a diffuser run's latest checkpoint")
    e.add_argument("--run-dir", required=True)
    e.add_argument("--out", required=True)
    e.add_argument("--dtype", choices=("float32", "float16"), default="float32",
                   help="weights on disk (float16: half the size; loaded back as float32)")

    add_gap_predictor_arguments(sub.add_parser("gap-predictor", help="the gap predictor of a diffusion bundle"))

    v = sub.add_parser("value", help="the value function J of a locomotion diffusion bundle (value-guided sampling)")
    v.add_argument("--bundle", required=True, help="the diffusion bundle it belongs to")
    add_dataset_arguments(v, "training windows (default: the bundle's env)", sources=True)
    v.add_argument("--run-dir", help="checkpoint folder (default runs/<bundle>-value)")
    v.add_argument("--bundle-out", help="bundle folder written at the end (default <bundle>-value beside it)")
    v.add_argument("--steps", type=int, default=20_000)
    v.add_argument("--batch-size", type=int, default=32)
    v.add_argument("--lr", type=float, default=2e-4)
    v.add_argument("--seed", type=int, default=0)
    v.add_argument("--checkpoint-every", type=int, default=500)
    v.add_argument("--time-budget-min", type=float)
    v.add_argument("--threads", type=int, default=0)
    v.add_argument("--resume", action="store_true")
    v.add_argument("--no-progress", action="store_true")
    add_device_argument(v)

    c = sub.add_parser("pair-classifier", help="the stacked-pair classifier of a stacking diffusion bundle "
                                               "(the learned goal objective of kuka-stacking-conditional)")
    c.add_argument("--bundle", required=True, help="the diffusion bundle whose plans it reads")
    add_dataset_arguments(c, "training windows (default: the bundle's env)", sources=True)
    c.add_argument("--run-dir", help="checkpoint folder (default runs/<bundle>-pairs)")
    c.add_argument("--bundle-out", help="bundle folder written at the end (default <bundle>-pairs beside it)")
    c.add_argument("--steps", type=int, default=20_000)
    c.add_argument("--batch-size", type=int, default=256)
    c.add_argument("--lr", type=float, default=1e-3)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--checkpoint-every", type=int, default=1000)
    c.add_argument("--time-budget-min", type=float)
    c.add_argument("--dtype", choices=("float32", "float16"), default="float32", help="weights on disk")
    c.add_argument("--threads", type=int, default=0)
    c.add_argument("--resume", action="store_true")
    c.add_argument("--no-progress", action="store_true")
    add_device_argument(c)


def add_nproc_argument(p) -> None:
    p.add_argument("--nproc", type=int, default=1,
                   help="training processes on this machine (DistributedDataParallel, gloo; default 1)")


# the product's gap-predictor targets; `rgg research train-gap-predictor` adds the study's
GAP_TARGETS = ("gap", "log_gap", "task_relative")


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
                   help="regress the gap (paper), log(1 + gap) (log_gap: for heavy-tailed gaps) or the gap "
                        "minus its task's mean (task_relative: needs --candidates-per-task > 1)")
    g.add_argument("--checkpoint-every", type=int, default=500)
    g.add_argument("--time-budget-min", type=float)
    g.add_argument("--threads", type=int, default=0)
    g.add_argument("--resume", action="store_true")
    g.add_argument("--no-progress", action="store_true")
    add_nproc_argument(g)
    add_device_argument(g)

def run(args) -> int:
    from rgg_ros.training.arguments import check_train_arguments

    check_train_arguments(args)
    if args.what == "gap-predictor":
        return run_gap_predictor(args)
    if args.what == "value":
        return run_value(args)
    if args.what == "pair-classifier":
        return run_pair_classifier(args)
    if args.what == "export":
        from rgg_ros.training.train_diffuser import export_checkpoint_bundle

        import torch

        out = export_checkpoint_bundle(args.run_dir, args.out, dtype=getattr(torch, args.dtype))
        print(f"bundle written to {out}")
        return 0
    import torch

    from rgg_ros.training.train_diffuser import train_diffuser
    from rgg_ros.training.trainer import TrainConfig

    device = device_from_args(args)
    check_processes(device, args.nproc)
    if args.threads:
        torch.set_num_threads(args.threads)
    env_from_dataset(args)
    model_cfg, batch_size = model_config_from_args(args)
    data = ensure_dataset(args.env, args.data, args.data_steps, progress=not args.no_progress,
                          dataset=getattr(args, "dataset", None))
    train_cfg = TrainConfig(steps=args.steps, batch_size=batch_size, learning_rate=args.lr,
                            checkpoint_every=args.checkpoint_every, seed=args.seed)
    run_dir = Path(args.run_dir or f"runs/{args.env}")
    bundle_out = Path(args.bundle_out) if args.bundle_out else run_dir / "bundle"
    command = "rgg " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[0].endswith("rgg") else None
    from rgg_ros.scale.ddp import run_ranks

    # train_diffuser's Trainer trains on the device of the block call_on_device opens (in each process)
    result, bundle = run_ranks(partial(call_on_device, str(device), train_diffuser), args.nproc, dict(
        data_path=data, model_cfg=model_cfg, train_cfg=train_cfg, run_dir=run_dir, bundle_out=bundle_out,
        resume=args.resume, time_budget_s=None if args.time_budget_min is None else 60.0 * args.time_budget_min,
        progress=not args.no_progress, command=command, init_from=args.init_from,
        repin_data=args.repin_data), threads=args.threads or None)
    print(f"step {result.step}/{train_cfg.steps}, loss {result.final_loss:.5f}, {result.seconds / 60:.1f} min")
    if bundle:
        print(f"bundle written to {bundle}")
    else:
        print(f"stopped before the end: continue with the same command plus --resume ({run_dir})")
    return 0


def model_config_from_args(args):
    """(DiffuserConfig, batch size) from the flags, the env's domain defaults, then Maze2D's."""
    from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
    from rgg_ros.diffusion.unet import UNetConfig
    from rgg_ros.domains import domain_for
    from rgg_ros.model_config import DiffuserConfig

    domain = domain_for(args.env)
    defaults = MAZE_DEFAULTS | {"horizon": DIFFUSER_HORIZON.get(args.env)} | domain.training_defaults()
    if getattr(args, "init_from", None):
        defaults |= bundle_model_defaults(args.init_from)

    def pick(name):
        value = getattr(args, name, None)
        return defaults.get(name) if value is None else value

    horizon = pick("horizon")
    if horizon is None:
        raise ValueError(f"no default horizon for {args.env}; pass --horizon")
    if horizon % pick("stride"):
        raise ValueError(f"--horizon {horizon} must be a multiple of --stride {pick('stride')}")
    mults = pick("dim_mults")
    mults = tuple(int(m) for m in mults.split(",")) if isinstance(mults, str) else tuple(mults)
    layout = domain.layout
    planned_actions = len(layout.actions) if defaults.get("plan_actions") else 0
    diffusion = DiffusionConfig(n_timesteps=pick("n_timesteps"),
                                **({"clip_denoised": defaults["clip_denoised"]} if "clip_denoised" in defaults else {}))
    model_cfg = DiffuserConfig(env=args.env, horizon=horizon, stride=pick("stride"),
                               observation_dim=layout.observation_dim, action_dim=planned_actions,
                               unet=UNetConfig(dim=pick("dim"), dim_mults=mults), diffusion=diffusion)
    return model_cfg, pick("batch_size")


def bundle_model_defaults(path) -> dict:
    """The model flags' values of a diffuser bundle (what --init-from continues)."""
    from rgg_ros.bundle import read_config, resolve_bundle

    model = read_config(resolve_bundle(path))["model"]
    return {"horizon": model["horizon"], "stride": model["stride"], "dim": model["unet"]["dim"],
            "dim_mults": tuple(model["unet"]["dim_mults"]), "n_timesteps": model["diffusion"]["n_timesteps"]}


def _beside_bundle(args, suffix: str, default_bundle_out):
    """What a network trained beside a diffusion bundle needs from the flags: the loaded bundle, its
    dataset, the run folder, the bundle to write, the TrainConfig and the trainer's common keywords."""
    import torch

    from rgg_ros.planner_factory import load_diffusion_bundle
    from rgg_ros.training.trainer import TrainConfig

    device = device_from_args(args)
    if args.threads:
        torch.set_num_threads(args.threads)
    base = load_diffusion_bundle(args.bundle, device=device)   # its schedule noises the batches there
    data = ensure_dataset(base.config.env, args.data, args.data_steps, progress=not args.no_progress,
                          dataset=getattr(args, "dataset", None))
    run_dir = Path(args.run_dir or f"runs/{Path(args.bundle).name}-{suffix}")
    bundle_out = Path(args.bundle_out or default_bundle_out(str(Path(args.bundle))))
    cfg = TrainConfig(steps=args.steps, batch_size=args.batch_size, learning_rate=args.lr,
                      checkpoint_every=args.checkpoint_every, seed=args.seed)
    command = "rgg " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[0].endswith("rgg") else None
    common = {"resume": args.resume, "progress": not args.no_progress, "command": command,
              "time_budget_s": None if args.time_budget_min is None else 60.0 * args.time_budget_min}
    return base, data, run_dir, bundle_out, cfg, common


def run_value(args) -> int:
    from rgg_ros.guidance.value_bundle import default_value_bundle
    from rgg_ros.training.train_value import train_value

    base, data, run_dir, bundle_out, cfg, common = _beside_bundle(args, "value", default_value_bundle)
    result, bundle, metrics = train_value(base, data, cfg, run_dir, bundle_out, **common)
    print(f"step {result.step}/{cfg.steps}, loss {result.final_loss:.5f}, {result.seconds / 60:.1f} min; "
          f"held-out fit {metrics}")
    print(f"bundle written to {bundle}" if bundle else f"stopped early: rerun with --resume ({run_dir})")
    return 0


# where `rgg train pair-classifier` trains: CPU until its held-out metrics move to the model's device
PAIR_CLASSIFIER_DEVICES = ("cpu",)


def run_pair_classifier(args) -> int:
    import torch

    from rgg_ros.domains.stacking_pairs import default_pair_bundle
    from rgg_ros.training.stacking_pairs_training import train_pair_classifier

    device = device_from_args(args)
    if device.type not in PAIR_CLASSIFIER_DEVICES:
        raise ValueError(f"--device {device}: pair-classifier training runs on "
                         f"{' or '.join(PAIR_CLASSIFIER_DEVICES)} only for now (its held-out metrics, "
                         f"rgg_ros/training/stacking_pairs_training.py, are computed on CPU tensors)")
    base, data, run_dir, bundle_out, cfg, common = _beside_bundle(args, "pairs", default_pair_bundle)
    with using_device(device):   # train_pair_classifier's Trainer trains there
        result, bundle, metrics = train_pair_classifier(base, data, cfg, run_dir, bundle_out, **common,
                                                        dtype=getattr(torch, args.dtype))
    print(f"step {result.step}/{cfg.steps}, loss {result.final_loss:.5f}, {result.seconds / 60:.1f} min")
    for band, m in metrics.get("holdout_by_t", {}).items():
        print(f"  held out, {band}: accuracy {m['accuracy']:.4f}, windows all right {m['window_accuracy']:.3f}, "
              f"AUROC {m.get('auroc', float('nan')):.4f}, BCE {m['bce']:.4f}")
    print(f"bundle written to {bundle}" if bundle else f"stopped early: rerun with --resume ({run_dir})")
    return 0


def run_gap_predictor(args, low_t_fraction: float = 0.0, train_backbone: bool = False) -> int:
    """Train a gap predictor; the keyword arguments are the study's deviations (paper: 0, frozen)."""
    import torch

    from rgg_ros.guidance.gap_predictor import GapPredictorConfig
    from rgg_ros.scale.ddp import run_ranks
    from rgg_ros.training.trainer import TrainConfig

    device = device_from_args(args)
    check_processes(device, getattr(args, "nproc", 1))
    if args.threads:
        torch.set_num_threads(args.threads)
    run_dir = Path(args.run_dir or f"runs/{Path(args.bundle).name}-gap")
    bundle_out = Path(args.bundle_out) if args.bundle_out else run_dir / "bundle"
    cfg = TrainConfig(steps=args.steps, batch_size=args.batch_size, learning_rate=args.lr,
                      checkpoint_every=args.checkpoint_every, seed=args.seed)
    command = "rgg " + " ".join(shlex.quote(a) for a in sys.argv[1:]) if sys.argv[0].endswith("rgg") else None
    result, bundle, metrics = run_ranks(train_gap_predictor_of, getattr(args, "nproc", 1), dict(
        bundle=args.bundle, labels_dir=args.labels, train_cfg=cfg, run_dir=run_dir, bundle_out=bundle_out,
        balanced=not args.no_balance, resume=args.resume,
        time_budget_s=None if args.time_budget_min is None else 60.0 * args.time_budget_min,
        progress=not args.no_progress, command=command, target=args.target,
        cfg=GapPredictorConfig(train_backbone=train_backbone), low_t_fraction=low_t_fraction, device=str(device)),
        threads=args.threads or None)
    print(f"step {result.step}/{cfg.steps}, loss {result.final_loss:.5f}, {result.seconds / 60:.1f} min; "
          f"held-out fit {metrics}")
    print(f"bundle written to {bundle}" if bundle else f"stopped early: rerun with --resume ({run_dir})")
    return 0


def train_gap_predictor_of(bundle, device: str = "cpu", **kwargs):
    """``train_gap_predictor`` with the planner of ``bundle`` on ``device`` (what each training
    process loads; the predictor trains where the planner is)."""
    from rgg_ros.planner_factory import load_planner
    from rgg_ros.training.train_gap_predictor import train_gap_predictor

    return train_gap_predictor(load_planner(bundle, device=device), **kwargs)
