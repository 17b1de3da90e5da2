"""Train the gap predictor (eq. "objective for gap predictor") and write its bundle.

Loss: || gap(tau^0) - G(tau^t, t) ||^2 with tau^t ~ q(tau^t | tau^0) at t uniform in [0, T), the
plan's conditions (Maze2D start and goal, locomotion the start) re-inpainted into tau^t. Batches
take half their plans from below the median gap
and half from above (the official code's balanced split), so rare high-gap plans are seen often.

``low_t_fraction`` (a deviation, default 0 = the paper's uniform t) draws that fraction of each
batch from the lowest eighth of the steps: RGG's selection and its last guided steps read G near
t = 0, where a plan's wall crossing is still visible, while uniform t spends 7/8 of the batch at
noise levels that hide it.

``target="crossing"`` (a diagnostic, not RGG) regresses the map's answer instead of the gap: 1 for
a labelled plan that crosses a wall, else 0. It asks what this network and this many plans can
learn with a perfect label, and what its gradient then does to plans.

``target="task_relative"`` (a deviation, for labels with several candidates per task) regresses
the gap minus the mean gap of the plan's task: G then learns how plans of one start/goal pair
differ, not how hard the pair is (which no sampler step can change). With several candidates per
task the held-out plans are whole tasks, and the within-task artifact AUROC is reported beside
the pooled one.

``target="log_gap"`` (a deviation) regresses log(1 + gap): the official locomotion reading's gaps are
heavy-tailed (a few plans hundreds of times the median), and a squared error on the raw gap spends
the predictor on that tail; on the log scale G ranks the bulk, and its gradient, d log(1 + gap), is
the raw one divided by 1 + gap. G then answers in log units, and so does the threshold calibrated
from it.
"""
from __future__ import annotations

import copy
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from rgg_ros.device import module_device
from rgg_ros.diffuser_model import conditions_at
from rgg_ros.diffusion.noise import standard_normal, uniform_timesteps
from rgg_ros.guidance.gap_bundle import save_gap_bundle
from rgg_ros.guidance.gap_predictor import GapPredictor, GapPredictorConfig
from rgg_ros.guidance.labelling import load_label_sets
from rgg_ros.guidance.sample_quality import auroc, average_ranks, within_task_auroc
from rgg_ros.guidance.sample_quality import spearman as rank_correlation
from rgg_ros.training.trainer import Trainer, TrainConfig, TrainResult

HOLDOUT_FRACTION = 0.05  # labelled plans kept out of training to report the predictor's fit
TARGETS = ("gap", "log_gap", "task_relative", "crossing")
LOW_T_DIVISOR = 8  # low_t_fraction's steps: t < T / LOW_T_DIVISOR
THRESHOLD_QUANTILE = 0.95  # calibrated b: this quantile of G on held-out plans that cross no wall


def balanced_indices(gaps: np.ndarray, batch_size: int, rng: np.random.Generator, low: np.ndarray,
                     high: np.ndarray) -> np.ndarray:
    half = batch_size // 2
    return np.concatenate([low[rng.integers(0, len(low), half)], high[rng.integers(0, len(high), batch_size - half)]])


def train_gap_predictor(planner, labels_dir, train_cfg: TrainConfig, run_dir: str | Path,
                        bundle_out: str | Path | None, cfg: GapPredictorConfig = GapPredictorConfig(),
                        balanced: bool = True, resume: bool = False, time_budget_s: float | None = None,
                        progress: bool = True, command: str | None = None,
                        target: str = "gap", low_t_fraction: float = 0.0) -> tuple[TrainResult, Path | None, dict]:
    if target not in TARGETS:
        raise ValueError(f"unknown target {target!r}; expected one of {TARGETS}")
    if not 0.0 <= low_t_fraction <= 1.0:
        raise ValueError(f"low_t_fraction must be in [0, 1], got {low_t_fraction}")
    dirs = [labels_dir] if isinstance(labels_dir, (str, Path)) else list(labels_dir)
    labels, manifests = load_label_sets(dirs)
    manifest = manifests[0]
    if manifest["bundle_sha256"] != planner.bundle_id:
        raise ValueError(f"{dirs[0]}: labels were made with diffusion bundle {manifest['bundle_sha256'][:12]}, "
                         f"not {planner.bundle_id[:12]}")
    task = labels.get("task")
    # several candidates per task: hold out whole tasks, so no held-out plan's task was trained on
    several = any(m["label_config"].get("candidates_per_task", 1) > 1 for m in manifests)
    if target == "task_relative":
        if task is None or not several:
            raise ValueError(f"{', '.join(map(str, dirs))}: target 'task_relative' needs labels with several candidates per task "
                             f"(rgg label --candidates-per-task 4)")
        labels["gaps"] = task_relative(labels["gaps"], task).astype(np.float32)
    if target == "crossing":
        labels["gaps"] = labels["artifacts"].astype(np.float32)
    if target == "log_gap":
        labels["gaps"] = log_gap(labels["gaps"]).astype(np.float32)
    plans = torch.from_numpy(labels["plans"])
    gaps = torch.from_numpy(labels["gaps"])
    n = len(gaps)
    holdout, train = holdout_split(n, task if several else None, train_cfg.seed)
    median = float(np.median(labels["gaps"][train]))
    low, high = train[labels["gaps"][train] <= median], train[labels["gaps"][train] > median]
    balanced = balanced and len(low) > 0 and len(high) > 0  # e.g. a 0/1 target with mostly ones
    diffusion = planner.diffusion
    knots = list(planner.domain.condition_knots(planner.config.knots).values())
    torch.manual_seed(train_cfg.seed)
    # built on the CPU (it copies the backbone and sizes its head with a CPU pass), trained on the
    # planner's device, where the diffusion model that noises its inputs is
    predictor = GapPredictor(cpu_copy(diffusion.model), cfg)

    def sample_batch(batch_size: int, rng: np.random.Generator):
        idx = balanced_indices(labels["gaps"], batch_size, rng, low, high) if balanced else \
            train[rng.integers(0, len(train), batch_size)]
        return plans[idx], gaps[idx]

    def loss_fn(model, batch, gen: torch.Generator) -> torch.Tensor:
        x0, target = batch
        t = training_timesteps(len(x0), diffusion.n_timesteps, low_t_fraction, x0.device, gen)
        x_t = diffusion.schedule.q_sample(x0, t, standard_normal(x0.shape, x0, gen))
        x_t = diffusion.apply_conditioning(x_t, conditions_at(x0, knots, diffusion.action_dim))
        return torch.mean((model(x_t, t) - target) ** 2)

    trainer = Trainer(predictor, loss_fn, sample_batch, train_cfg, run_dir, desc="gap predictor",
                      device=getattr(planner, "device", None))
    result = trainer.train(resume=resume, time_budget_s=time_budget_s, progress=progress)
    metrics = holdout_metrics(trainer.ema, diffusion, plans[holdout], gaps[holdout], labels["artifacts"][holdout],
                              None if task is None else task[holdout],
                              labels["worst_errors"][holdout] if "worst_errors" in labels else None)
    if not result.finished or bundle_out is None:
        return result, None, metrics
    recorded = ("bundle_sha256", "data_sha256", "gap_config", "sampler", "label_config", "guidance")
    records = [{k: m.get(k) for k in recorded} for m in manifests]
    training = {"command": command or " ".join(sys.argv),
                "labels": str(dirs[0]) if len(dirs) == 1 else [str(d) for d in dirs],
                "labels_manifest": records[0],
                "labelled_plans": n, "holdout": len(holdout), "balanced": balanced, "target": target,
                "low_t_fraction": low_t_fraction, "gap_predictor": cfg.to_dict(),
                "train_config": asdict(train_cfg), "steps": result.step, "seconds": round(result.seconds, 1),
                "final_loss": result.final_loss}
    if len(records) > 1:
        training["more_labels_manifests"] = records[1:]
    out = save_gap_bundle(bundle_out, trainer.ema, planner.bundle_id, training, metrics)
    return result, out, metrics


def cpu_copy(module: torch.nn.Module) -> torch.nn.Module:
    """``module`` itself where it is on the CPU, else a CPU copy of it."""
    return module if module_device(module).type == "cpu" else copy.deepcopy(module).cpu()


def training_timesteps(batch_size: int, n_timesteps: int, low_t_fraction: float, device,
                       gen: torch.Generator) -> torch.Tensor:
    """t ~ U{0..T-1} (paper), with the first round(low_t_fraction * batch) drawn from t < T / 8."""
    t = uniform_timesteps(batch_size, n_timesteps, device, gen)
    n_low = int(round(low_t_fraction * batch_size))
    if n_low:
        t[:n_low] = uniform_timesteps(n_low, max(1, n_timesteps // LOW_T_DIVISOR), device, gen)
    return t


def log_gap(gaps: np.ndarray) -> np.ndarray:
    """log(1 + gap): the target of ``target="log_gap"``; a gap is a squared distance, never below 0."""
    if (gaps < 0).any():
        raise ValueError(f"log_gap needs gaps >= 0; the labels hold {int((gaps < 0).sum())} below 0")
    return np.log1p(gaps)


def task_relative(gaps: np.ndarray, task: np.ndarray) -> np.ndarray:
    """Each gap minus the mean gap of its task."""
    _, inverse, counts = np.unique(task, return_inverse=True, return_counts=True)
    means = np.bincount(inverse, weights=gaps) / counts
    return gaps - means[inverse]


def holdout_split(n: int, task: np.ndarray | None, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(holdout, train) plan indices: HOLDOUT_FRACTION of the plans, or of the tasks when given."""
    rng = np.random.default_rng(seed)
    if task is None:
        order = rng.permutation(n)
        return order[: int(n * HOLDOUT_FRACTION)], order[int(n * HOLDOUT_FRACTION):]
    tasks = rng.permutation(np.unique(task))
    held = np.isin(task, tasks[: int(len(tasks) * HOLDOUT_FRACTION)])
    return np.flatnonzero(held), np.flatnonzero(~held)


def within_task_auroc_of(pred: np.ndarray, artifacts: np.ndarray, task: np.ndarray) -> float | None:
    """Within-task artifact AUROC of predictions grouped by task."""
    groups = [np.flatnonzero(task == t) for t in np.unique(task)]
    return within_task_auroc([pred[g] for g in groups], [artifacts[g] for g in groups])


@torch.no_grad()
def holdout_metrics(predictor, diffusion, plans, gaps, artifacts, task=None, worst_errors=None) -> dict:
    """Fit of G(tau^0, 0) on held-out plans: MSE, Spearman rank correlation, artifact AUROC
    (pooled, and within tasks when the labels have several candidates per task), and where the
    domain measures how wrong a transition is, the rank correlation of G with the worst one."""
    if len(gaps) == 0:
        return {}
    device = module_device(predictor)
    pred = predictor(plans.to(device), torch.zeros(len(plans), dtype=torch.long, device=device)).cpu().numpy()
    g = gaps.numpy()
    spearman = float(np.corrcoef(average_ranks(pred), average_ranks(g))[0, 1])
    clean = pred[~artifacts] if (~artifacts).any() else pred
    out = {"holdout_mse": float(np.mean((pred - g) ** 2)), "holdout_spearman": spearman,
           "holdout_plans": int(len(g)),
           # b for the node's artifact flag: few clean plans exceed it (the paper leaves b open)
           "gap_threshold": float(np.quantile(clean, THRESHOLD_QUANTILE))}
    if 0 < artifacts.sum() < len(artifacts):
        out["holdout_artifact_auroc"] = auroc(pred, artifacts)
    if worst_errors is not None and np.isfinite(worst_errors).all():
        out["holdout_error_spearman"] = rank_correlation(pred, worst_errors)
    if task is not None and len(np.unique(task)) < len(task):
        out["holdout_within_task_auroc"] = within_task_auroc_of(pred, artifacts, task)
    return out
