"""Train a Diffuser model on a domain's dataset and write its bundle.

Diffuser's recipe (x0-prediction, cosine schedule, Adam 2e-4, EMA 0.995); docs/methods.md,
docs/locomotion-planning.md and docs/stacking.md give the sizes we chose and why. The domain cuts
the training windows, fits the normalizer and names the knots its conditions are inpainted at:
Maze2D goal-conditioned strided windows, LimitsNormalizer, start/goal inpainting; locomotion
[action, observation] windows inside episodes, GaussianNormalizer, the start at knot 0 only (the
first action's loss weighted by ``action_weight``); stacking strided state windows inside each
demonstration, widened limits, the start at knot 0.
"""
from __future__ import annotations

import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from rgg_ros.bundle import save_bundle
from rgg_ros.bundle_schema import DIFFUSER_KIND, FieldError, check_diffuser_model
from rgg_ros.diffuser_model import build_diffusion, conditions_at
from rgg_ros.diffusion.normalizers import LimitsNormalizer, normalizer_from_dict
from rgg_ros.domains import domain_for
from rgg_ros.model_config import DiffuserConfig
from rgg_ros.training.trainer import CHECKPOINT_NAME, Trainer, TrainConfig, TrainResult

MODEL_CONFIG_NAME = "model_config.json"
RUN_DATA_NAME = "data.json"   # the dataset a run trains on, pinned at its start


def dataset_name(meta: dict) -> str | None:
    """The env a dataset is for, as models name it (maze2d-large, hopper-medium)."""
    params = meta["params"]
    if "kind" in params and "env" in params:
        return f"{params['env']}-{params['kind']}"
    return params.get("env")


def pin_run_data(run_dir: str | Path, data_path, meta: dict, resume: bool, repin: bool = False) -> None:
    """Record the dataset's hash in a new run; refuse to resume a run on other data (a dataset
    regenerated under a run would silently change its normalizer and its windows mid-training).
    ``repin``: resume on the new data anyway, recording the hash it replaces: for a run carried to
    another machine, whose regenerated dataset is the same collection but not byte-identical (the
    normalizer is the run's own, fitted at its start, so only the windows drawn change)."""
    pin = Path(run_dir) / RUN_DATA_NAME
    if resume and pin.is_file():
        pinned_record = json.loads(pin.read_text())
        pinned = pinned_record["content_sha256"]
        if pinned == meta["content_sha256"]:
            return
        if not repin:
            raise ValueError(f"{data_path}: content hash {meta['content_sha256'][:12]} differs from the "
                             f"{pinned[:12]} this run started on ({pin}); the dataset changed: start a new --run-dir "
                             f"(or resume on it with --repin-data, recorded in the run)")
        replaced = pinned_record.get("replaced", []) + [{"path": pinned_record["path"], "content_sha256": pinned}]
        pin.write_text(json.dumps({"path": str(data_path), "content_sha256": meta["content_sha256"],
                                   "replaced": replaced}, indent=2))
        return
    Path(run_dir).mkdir(parents=True, exist_ok=True)
    pin.write_text(json.dumps({"path": str(data_path), "content_sha256": meta["content_sha256"]}, indent=2))


def start_condition(x0: torch.Tensor, action_dim: int) -> dict[int, torch.Tensor]:
    """Locomotion's one condition: the first state, at knot 0."""
    return {0: x0[:, 0, action_dim:]}


def train_diffuser(data_path: str | Path, model_cfg: DiffuserConfig, train_cfg: TrainConfig,
                   run_dir: str | Path, bundle_out: str | Path | None = None, resume: bool = False,
                   stop_at: int | None = None, time_budget_s: float | None = None,
                   progress: bool = True, command: str | None = None,
                   init_from: str | Path | None = None, repin_data: bool = False) -> tuple[TrainResult, Path | None]:
    """Train (or resume) and, when the run finishes, write the bundle with the EMA weights.
    ``init_from``: a diffuser bundle whose weights, normalizer and step count a new run starts from
    (training it further); ``model_cfg`` must then describe the same network. ``repin_data``: resume
    on a dataset whose hash differs from the run's (``pin_run_data``)."""
    if not isinstance(train_cfg, TrainConfig):
        raise TypeError(f"train_cfg must be a TrainConfig, got {type(train_cfg).__name__}")
    check_model_config(model_cfg, fitted=False)
    domain = domain_for(model_cfg.env)
    arrays, meta = domain.read_dataset(data_path)
    try:
        sampler = domain.training_windows(arrays, model_cfg)
    except ValueError as e:
        raise ValueError(f"{data_path}: {e}") from None
    if dataset_name(meta) not in (None, model_cfg.env, Path(domain.default_dataset()).stem):
        raise ValueError(f"{data_path}: dataset is for {dataset_name(meta)}, the model for {model_cfg.env}")
    pin_run_data(run_dir, data_path, meta, resume, repin_data)
    start = None
    if init_from is not None and not (resume and (Path(run_dir) / CHECKPOINT_NAME).is_file()):
        start = read_start_bundle(init_from, model_cfg)
        model_cfg.normalizer = start.config.normalizer    # the data it was trained on, normalized as then
    if not model_cfg.normalizer:
        model_cfg.normalizer = domain.fit_normalizer(sampler, arrays).to_dict()
    check_model_config(model_cfg, fitted=True)  # e.g. a dataset dimension that never varies
    normalizer = normalizer_from_dict(model_cfg.normalizer)
    Path(run_dir).mkdir(parents=True, exist_ok=True)
    # beside the checkpoint, so an intermediate checkpoint can be exported as a bundle
    (Path(run_dir) / MODEL_CONFIG_NAME).write_text(json.dumps(model_cfg.to_dict(), indent=2))
    torch.manual_seed(train_cfg.seed)  # weight initialisation
    diffusion = build_diffusion(model_cfg)
    condition_knots = list(domain.condition_knots(model_cfg.knots).values())

    def sample_batch(batch_size: int, rng: np.random.Generator) -> torch.Tensor:
        return torch.from_numpy(normalizer.normalize(sampler.sample(batch_size, rng)))

    def loss_fn(model, x0: torch.Tensor, gen: torch.Generator) -> torch.Tensor:
        cond = conditions_at(x0, condition_knots, model_cfg.action_dim)
        loss, _ = model.loss(x0, cond, generator=gen)
        return loss

    trainer = Trainer(diffusion, loss_fn, sample_batch, train_cfg, run_dir, desc=f"diffuser {model_cfg.env}")
    if start is not None:
        if start.steps >= train_cfg.steps:
            raise ValueError(f"{init_from}: the bundle was trained for {start.steps} steps already; "
                             f"--steps {train_cfg.steps} must be more")
        trainer.start_from(start.weights, start.steps, start.seconds, start.losses)
        (Path(run_dir) / INIT_NAME).write_text(json.dumps({"bundle": str(init_from), "steps": start.steps}))
        resume = True
    result = trainer.train(resume=resume, stop_at=stop_at, time_budget_s=time_budget_s, progress=progress)
    if not result.finished or bundle_out is None:
        return result, None
    training = {
        "command": command or " ".join(sys.argv),
        "data": {"path": str(data_path), "content_sha256": meta["content_sha256"],
                 "params": meta["params"], "windows": len(sampler)},
        "train_config": asdict(train_cfg),
        "steps": result.step,
        "seconds": round(result.seconds, 1),
        "final_loss": result.final_loss,
        "loss_curve": result.losses[:: max(1, len(result.losses) // 50)],
        "torch_threads": torch.get_num_threads(),
    }
    init = json.loads((Path(run_dir) / INIT_NAME).read_text()) if (Path(run_dir) / INIT_NAME).is_file() else None
    if init:
        training["init_from"] = init
    replaced = json.loads((Path(run_dir) / RUN_DATA_NAME).read_text()).get("replaced")
    if replaced:
        training["data"]["replaced"] = replaced   # earlier parts of the run trained on these
    out = save_bundle(bundle_out, DIFFUSER_KIND, model_cfg.to_dict(), trainer.ema.state_dict(), training=training)
    return result, out


INIT_NAME = "init_from.json"   # the bundle a warm-started run began from


@dataclass
class StartBundle:
    config: DiffuserConfig
    weights: dict
    steps: int
    seconds: float
    losses: list


def read_start_bundle(path: str | Path, model_cfg: DiffuserConfig) -> StartBundle:
    """The weights and training record of the diffuser bundle a run continues, refusing one whose
    network differs from ``model_cfg``'s (env, horizon, stride, widths, diffusion steps)."""
    from rgg_ros.bundle import load_weights_into, read_config, resolve_bundle

    folder = resolve_bundle(path)
    raw = read_config(folder)
    if raw["kind"] != DIFFUSER_KIND:
        raise ValueError(f"{path}: a {raw['kind']!r} bundle; --init-from takes a diffuser bundle")
    cfg = DiffuserConfig.from_dict(raw["model"])
    mine, theirs = model_cfg.to_dict(), cfg.to_dict()
    mine.pop("normalizer"), theirs.pop("normalizer")
    if mine != theirs:
        differ = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
        raise ValueError(f"{path}: --init-from bundle's model differs from the flags' in {', '.join(differ)} "
                         f"({ {k: theirs.get(k) for k in differ} } against { {k: mine.get(k) for k in differ} })")
    training = raw.get("training", {})
    steps = training.get("steps")
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"{path}: the bundle records no training step count; it cannot be continued")
    diffusion = build_diffusion(cfg)
    load_weights_into(folder, diffusion, raw)
    return StartBundle(cfg, diffusion.state_dict(), steps, float(training.get("seconds") or 0.0),
                       list(training.get("loss_curve") or []))


def check_model_config(model_cfg: DiffuserConfig, fitted: bool) -> None:
    """Refuse, before any training, a model config its bundle would be refused for."""
    d = model_cfg.to_dict()
    if not fitted and not d["normalizer"]:
        d["normalizer"] = LimitsNormalizer([-1.0] * model_cfg.transition_dim, [1.0] * model_cfg.transition_dim).to_dict()
    try:
        check_diffuser_model(json.loads(json.dumps(d)))
    except FieldError as e:
        raise ValueError(f"model config: {e}") from None


def export_checkpoint_bundle(run_dir: str | Path, bundle_out: str | Path, command: str | None = None,
                             dtype: torch.dtype = torch.float32) -> Path:
    """Write a bundle from a run's latest checkpoint (its EMA weights), e.g. an early "weak" model;
    ``dtype`` float16 halves the file (weights are cast back to float32 on loading)."""
    from rgg_ros.training.checkpoint import load_checkpoint
    from rgg_ros.training.trainer import CHECKPOINT_NAME

    run_dir = Path(run_dir)
    cfg_path = run_dir / MODEL_CONFIG_NAME
    if not cfg_path.is_file():
        raise FileNotFoundError(f"{run_dir}: no {MODEL_CONFIG_NAME} (not a diffuser run folder)")
    try:
        model_config = json.loads(cfg_path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{cfg_path}: unreadable model config ({e})") from None
    tensors, meta = load_checkpoint(run_dir / CHECKPOINT_NAME)  # content hash verified there
    ema = {k[4:]: v for k, v in tensors.items() if k.startswith("ema.")}
    training = {"command": command or " ".join(sys.argv), "exported_from": str(run_dir),
                "steps": meta["step"], "seconds": round(meta["seconds"], 1),
                "final_loss": meta["losses"][-1] if meta["losses"] else None,
                "loss_curve": meta["losses"][:: max(1, len(meta["losses"]) // 50)],
                "train_config": meta["train_config"]}
    return save_bundle(bundle_out, DIFFUSER_KIND, model_config, ema, training=training, dtype=dtype)
