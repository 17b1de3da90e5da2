"""Train the stacked-pair classifier of a stacking diffusion bundle and write its bundle.

Data: the diffusion model's own training windows (``Domain.training_windows``: 32 knots at stride
4 inside one demonstration), in the bundle's normalized units; the label of a window is
``pair_labels`` (``stacked_on``) of its final knot, the state the classifier reads. Loss: binary
cross-entropy over the 12 logits of that knot of x_t ~ q(x_t | x_0), t uniform in [0, T), the
diffusion model's own cosine schedule (the noise is independent per entry, so noising the knot
the classifier reads is noising the window). Whole demonstrations are held out to report
accuracy and AUROC per band of t. Adam, EMA, atomic checkpoints and exact resume: ``Trainer``.
"""
from __future__ import annotations

import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from rgg_ros.diffusion.noise import standard_normal, uniform_timesteps
from rgg_ros.domains.stacking_pairs import PairClassifier, PairClassifierConfig, pair_labels, save_pair_bundle
from rgg_ros.guidance.sample_quality import auroc
from rgg_ros.guidance.value_bundle import plan_space_hash
from rgg_ros.training.train_diffuser import dataset_name, pin_run_data
from rgg_ros.training.trainer import Trainer, TrainConfig, TrainResult

HOLDOUT_FRACTION = 0.1          # of the demonstrations
HOLDOUT_WINDOWS = 4000          # held-out windows scored per band of t
T_BANDS = ((0, 1), (1, 8), (8, 24), (24, 48), (48, 64))   # [lo, hi) in steps of T = 64; scaled to T


def window_rows(windows, knot: int) -> np.ndarray:
    """The dataset row of each training window's knot ``knot`` (``windows``: a WindowSampler)."""
    k = knot % windows.knots
    rows = windows.starts + windows.stride * k
    if np.any(rows > windows.last_row):
        raise ValueError("a training window runs past its demonstration (padded windows are not labelled)")
    return rows


def demonstration_of(rows: np.ndarray, timeouts: np.ndarray) -> np.ndarray:
    """The demonstration index of each dataset row (a demonstration ends at a timeout flag)."""
    ends = np.flatnonzero(np.asarray(timeouts, dtype=bool))
    return np.searchsorted(ends, rows)


def holdout_split(windows, timeouts, seed: int, fraction: float = HOLDOUT_FRACTION) -> tuple[np.ndarray, np.ndarray]:
    """(train, held-out) window indices; whole demonstrations are held out."""
    demo = demonstration_of(windows.starts, timeouts)
    n_demos = int(demo.max()) + 1
    held = np.random.default_rng(seed).permutation(n_demos)[:max(1, int(round(fraction * n_demos)))]
    is_held = np.isin(demo, held)
    if is_held.all():      # one demonstration: nothing to train on otherwise
        is_held[:] = False
    return np.flatnonzero(~is_held), np.flatnonzero(is_held)


def classifier_loss(classifier: PairClassifier, schedule, x0: torch.Tensor, labels: torch.Tensor,
                    gen: torch.Generator) -> torch.Tensor:
    """BCE of the 12 logits of x_t ~ q(x_t | x_0) (x0: (B, state_dim) normalized knots) to the labels."""
    t = uniform_timesteps(len(x0), schedule.n_timesteps, x0.device, gen)
    x_t = schedule.q_sample(x0, t, standard_normal(x0.shape, x0, gen))
    return torch.nn.functional.binary_cross_entropy_with_logits(classifier(x_t, t), labels)


def train_pair_classifier(base, data_path, train_cfg: TrainConfig, run_dir, bundle_out=None,
                          cfg: PairClassifierConfig = PairClassifierConfig(), resume: bool = False,
                          time_budget_s: float | None = None, progress: bool = True, command: str | None = None,
                          dtype: torch.dtype = torch.float32) -> tuple[TrainResult, Path | None, dict]:
    """Train (or resume) the pair classifier for ``base``'s diffusion model (a LoadedDiffusion) on
    the dataset it was trained on."""
    from rgg_ros.diffusion.normalizers import normalizer_from_dict
    from rgg_ros.domains import domain_for

    mc = base.config
    domain = domain_for(mc.env)
    if getattr(domain, "family", None) != "stacking":
        raise ValueError(f"{mc.env}: pair classifiers are for the stacking models")
    if cfg.state_dim != mc.transition_dim:
        raise ValueError(f"the classifier reads {cfg.state_dim}-dim states, the model plans {mc.transition_dim}")
    arrays, meta = domain.read_dataset(data_path)
    if dataset_name(meta) not in (None, mc.env, Path(domain.default_dataset()).stem):
        raise ValueError(f"{data_path}: dataset is for {dataset_name(meta)}, the model for {mc.env}")
    pin_run_data(run_dir, data_path, meta, resume)
    windows = domain.training_windows(arrays, mc)
    rows = window_rows(windows, cfg.knot)
    normalize = normalizer_from_dict(mc.normalizer).normalize
    states = normalize(arrays["observations"][rows].astype(np.float32)).astype(np.float32)
    labels = pair_labels(arrays["observations"][rows].astype(np.float64), domain.task)
    train_rows, held_rows = holdout_split(windows, arrays["timeouts"], train_cfg.seed)
    torch.manual_seed(train_cfg.seed)
    classifier = PairClassifier(cfg)
    schedule = base.diffusion.schedule

    def sample_batch(batch_size: int, rng: np.random.Generator):
        idx = train_rows[rng.integers(0, len(train_rows), batch_size)]
        return torch.from_numpy(states[idx]), torch.from_numpy(labels[idx])

    def loss_fn(model, batch, gen: torch.Generator) -> torch.Tensor:
        x0, y = batch
        return classifier_loss(model, schedule, x0, y, gen)

    trainer = Trainer(classifier, loss_fn, sample_batch, train_cfg, run_dir, desc=f"pair classifier {mc.env}")
    result = trainer.train(resume=resume, time_budget_s=time_budget_s, progress=progress)
    pick = np.random.default_rng(train_cfg.seed + 1).permutation(held_rows)[:HOLDOUT_WINDOWS]
    metrics = holdout_metrics(trainer.ema, schedule, states[pick], labels[pick], seed=train_cfg.seed)
    metrics |= {"holdout_demonstrations_fraction": HOLDOUT_FRACTION, "holdout_windows": int(len(held_rows)),
                "train_windows": int(len(train_rows)), "positive_rate": float(labels[train_rows].mean())}
    if not result.finished or bundle_out is None:
        return result, None, metrics
    training = {"command": command or " ".join(sys.argv),
                "data": {"path": str(data_path), "content_sha256": meta["content_sha256"], "windows": len(windows)},
                "diffusion_bundle_sha256": base.bundle_id,
                "train_config": asdict(train_cfg), "steps": result.step, "seconds": round(result.seconds, 1),
                "final_loss": result.final_loss, "loss_curve": result.losses[:: max(1, len(result.losses) // 50)],
                "torch_threads": torch.get_num_threads()}
    out = save_pair_bundle(bundle_out, trainer.ema, plan_space_hash(mc), training, metrics, dtype=dtype)
    return result, out, metrics


def t_bands(n_timesteps: int) -> list[tuple[int, int]]:
    """T_BANDS (given for T = 64) scaled to ``n_timesteps``, empty bands dropped."""
    out = []
    for lo, hi in T_BANDS:
        a, b = (0, 1) if lo == 0 else (max(1, lo * n_timesteps // 64), hi * n_timesteps // 64)
        if b > a and (not out or a >= out[-1][1]):
            out.append((a, b))
    return out


@torch.no_grad()
def holdout_metrics(classifier: PairClassifier, schedule, states: np.ndarray, labels: np.ndarray,
                    seed: int = 0) -> dict:
    """Per band of t: accuracy of the 12 decisions at p = 0.5, of whole windows (all 12 right),
    AUROC pooled over the 12 logits, and the BCE; the windows noised with a fixed seed."""
    if len(states) == 0:
        return {}
    gen = torch.Generator().manual_seed(seed)
    x0, y = torch.from_numpy(states), labels.astype(bool)
    bands = {}
    for lo, hi in t_bands(schedule.n_timesteps):
        t = torch.randint(lo, hi, (len(x0),), generator=gen)
        x_t = schedule.q_sample(x0, t, torch.randn(x0.shape, generator=gen))
        logits = classifier(x_t, t)
        p = torch.sigmoid(logits).numpy()
        bce = float(torch.nn.functional.binary_cross_entropy_with_logits(logits, torch.from_numpy(labels)))
        entry = {"accuracy": float(((p > 0.5) == y).mean()), "window_accuracy": float(((p > 0.5) == y).all(1).mean()),
                 "bce": bce, "windows": int(len(x0))}
        if y.any() and (~y).any():
            entry["auroc"] = auroc(p.reshape(-1), y.reshape(-1))
        bands[f"t{lo}-{hi - 1}"] = entry
    return {"holdout_by_t": bands}
