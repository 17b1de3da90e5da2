"""Train the value function J_phi of a locomotion diffusion bundle and write its bundle.

Loss: || V(tau^0) - J(tau^t, t) ||^2 with tau^t ~ q(tau^t | tau^0) at t uniform in [0, T), the
start re-inpainted into tau^t (Diffuser's ValueDiffusion); V is the discounted return from the
window's first state (``rgg_ros.data.transition_windows``). The loss is taken on the standardized
return (the head's output), which only rescales it.
"""
from __future__ import annotations

import sys
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import torch

from rgg_ros.device import module_device
from rgg_ros.data.transition_windows import DISCOUNT, TERMINATION_PENALTY, TransitionWindows
from rgg_ros.diffusion.noise import standard_normal, uniform_timesteps
from rgg_ros.guidance.value_bundle import plan_space_hash, save_value_bundle
from rgg_ros.guidance.value_function import ValueConfig, ValueFunction
from rgg_ros.training.train_diffuser import dataset_name, pin_run_data, start_condition
from rgg_ros.training.trainer import Trainer, TrainConfig, TrainResult

HOLDOUT_WINDOWS = 2000   # windows kept out of training to report the fit


def value_windows(arrays: dict, knots: int, cfg: ValueConfig) -> TransitionWindows:
    return TransitionWindows(arrays, knots, cfg.discount, cfg.termination_penalty)


def value_loss(value: ValueFunction, diffusion, x0: torch.Tensor, target: torch.Tensor,
               gen: torch.Generator) -> torch.Tensor:
    """Diffuser's ValueDiffusion.p_losses: MSE of J(tau^t, t) to the return of tau^0."""
    t = uniform_timesteps(len(x0), diffusion.n_timesteps, x0.device, gen)
    x_t = diffusion.schedule.q_sample(x0, t, standard_normal(x0.shape, x0, gen))
    x_t = diffusion.apply_conditioning(x_t, start_condition(x0, diffusion.action_dim))
    c = value.value_cfg
    return torch.mean((value.standardized(x_t, t) - (target - c.target_mean) / c.target_std) ** 2)


def train_value(base, data_path, train_cfg: TrainConfig, run_dir, bundle_out=None,
                cfg: ValueConfig = ValueConfig(discount=DISCOUNT, termination_penalty=TERMINATION_PENALTY),
                resume: bool = False, time_budget_s: float | None = None, progress: bool = True,
                command: str | None = None) -> tuple[TrainResult, Path | None, dict]:
    """Train (or resume) J_phi for ``base``'s diffusion model (a LoadedDiffusion) on the dataset it
    was trained on, on the device that model is on (``load_diffusion_bundle(..., device=...)``)."""
    from rgg_ros.diffusion.normalizers import normalizer_from_dict
    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

    mc = base.config
    if mc.action_dim == 0:
        raise ValueError(f"{mc.env}: the diffusion model plans no actions; value functions are for locomotion models")
    arrays, meta = load_locomotion_dataset(data_path)
    if dataset_name(meta) != mc.env:
        raise ValueError(f"{data_path}: dataset is for {dataset_name(meta)}, the model for {mc.env}")
    pin_run_data(run_dir, data_path, meta, resume)
    windows = value_windows(arrays, mc.knots, cfg)
    holdout = np.random.default_rng(train_cfg.seed).choice(len(windows), size=min(HOLDOUT_WINDOWS, len(windows) // 10),
                                                           replace=False)
    train_rows = np.setdiff1d(np.arange(len(windows)), holdout)
    cfg = replace(cfg, target_mean=float(windows.values[train_rows].mean()),
                  target_std=float(max(windows.values[train_rows].std(), 1e-6)))
    torch.manual_seed(train_cfg.seed)
    value = ValueFunction(mc.transition_dim, mc.knots, mc.unet, cfg)
    normalize = normalizer_from_dict(mc.normalizer).normalize
    diffusion = base.diffusion

    def sample_batch(batch_size: int, rng: np.random.Generator):
        idx = train_rows[rng.integers(0, len(train_rows), batch_size)]
        return torch.from_numpy(normalize(windows.windows(idx))), torch.from_numpy(windows.values[idx])

    def loss_fn(model, batch, gen: torch.Generator) -> torch.Tensor:
        x0, target = batch
        return value_loss(model, diffusion, x0, target, gen)

    trainer = Trainer(value, loss_fn, sample_batch, train_cfg, run_dir, desc=f"value {mc.env}",
                      device=module_device(diffusion))
    result = trainer.train(resume=resume, time_budget_s=time_budget_s, progress=progress)
    metrics = holdout_metrics(trainer.ema, torch.from_numpy(normalize(windows.windows(holdout))),
                              windows.values[holdout])
    if not result.finished or bundle_out is None:
        return result, None, metrics
    training = {"command": command or " ".join(sys.argv),
                "data": {"path": str(data_path), "content_sha256": meta["content_sha256"], "windows": len(windows)},
                "train_config": asdict(train_cfg), "steps": result.step, "seconds": round(result.seconds, 1),
                "final_loss": result.final_loss, "loss_curve": result.losses[:: max(1, len(result.losses) // 50)],
                "torch_threads": torch.get_num_threads()}
    out = save_value_bundle(bundle_out, trainer.ema, plan_space_hash(mc), training, metrics)
    return result, out, metrics


@torch.no_grad()
def holdout_metrics(value: ValueFunction, plans: torch.Tensor, returns: np.ndarray) -> dict:
    """Fit of J(tau^0, 0) on held-out windows: RMSE in return units, and the correlation."""
    if len(returns) < 2:
        return {}
    device = module_device(value)
    pred = value(plans.to(device), torch.zeros(len(plans), dtype=torch.long, device=device)).cpu().numpy()
    return {"holdout_rmse": float(np.sqrt(np.mean((pred - returns) ** 2))),
            "holdout_return_std": float(np.std(returns)),
            "holdout_correlation": float(np.corrcoef(pred, returns)[0, 1]), "holdout_windows": int(len(returns))}
