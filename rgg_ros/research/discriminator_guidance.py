"""Discriminator guidance (the paper's appendix baseline; Kim et al. 2022): a classifier of real
dataset windows against generated plans, guiding with its log-odds log D / (1 - D).

The classifier has the gap predictor's architecture (the diffusion model's frozen down path, a
trainable mid part and head) with one logit out, trained with binary cross-entropy on noised
plans tau^t at uniform t (start and goal re-inpainted), real windows labelled 1.
"""
from __future__ import annotations

import sys
from dataclasses import asdict

import numpy as np
import torch
import torch.nn.functional as F

from rgg_ros.data.windows import WindowSampler
from rgg_ros.diffuser_model import inpainting_conditions
from rgg_ros.diffusion.noise import standard_normal, uniform_timesteps
from rgg_ros.guidance.gap_bundle import DISCRIMINATOR_KIND, save_gap_bundle
from rgg_ros.guidance.gap_predictor import GapPredictor, GapPredictorConfig
from rgg_ros.guidance.labelling import load_labels
from rgg_ros.training.trainer import Trainer, TrainConfig
from sim_bridge.data.dataset_io import load_dataset


class DiscriminatorGuide:
    """Guide object for the sampler: objective = the classifier's logit (log-odds of "real")."""

    def __init__(self, discriminator, alpha: float, n_guide_steps: int = 2, t_stopgrad: int = 2):
        self.discriminator = discriminator
        self.scale, self.n_guide_steps, self.t_stopgrad = alpha, n_guide_steps, t_stopgrad

    def gradients(self, x: torch.Tensor, cond, t: torch.Tensor):
        x = x.detach().requires_grad_(True)
        logit = self.discriminator(x, t)
        (grad,) = torch.autograd.grad(logit.sum(), x)
        return logit.detach(), grad


def train_discriminator(planner, labels_dir, data_path, train_cfg: TrainConfig, run_dir, bundle_out,
                        progress: bool = True, resume: bool = False, command: str | None = None):
    labels, manifest = load_labels(labels_dir)
    if manifest["bundle_sha256"] != planner.bundle_id:
        raise ValueError(f"{labels_dir}: labels belong to another diffusion bundle")
    arrays, _ = load_dataset(data_path)
    c = planner.config
    real = WindowSampler(arrays["observations"], arrays["infos/goal"], arrays["timeouts"], c.knots, c.stride)
    fake = torch.from_numpy(labels["plans"])
    diffusion = planner.diffusion
    torch.manual_seed(train_cfg.seed)
    net = GapPredictor(diffusion.model, GapPredictorConfig())

    def sample_batch(batch_size: int, rng: np.random.Generator):
        half = batch_size // 2
        r = torch.from_numpy(planner.normalizer.normalize(real.sample(half, rng)))
        f = fake[rng.integers(0, len(fake), batch_size - half)]
        return torch.cat([r, f]), torch.cat([torch.ones(half), torch.zeros(batch_size - half)])

    def loss_fn(model, batch, gen):
        x0, y = batch
        t = uniform_timesteps(len(x0), diffusion.n_timesteps, x0.device, gen)
        x_t = diffusion.schedule.q_sample(x0, t, standard_normal(x0.shape, x0, gen))
        x_t = diffusion.apply_conditioning(x_t, inpainting_conditions(x0, diffusion.action_dim))
        return F.binary_cross_entropy_with_logits(model(x_t, t), y)

    trainer = Trainer(net, loss_fn, sample_batch, train_cfg, run_dir, desc="discriminator")
    result = trainer.train(resume=resume, progress=progress)
    if not result.finished:
        return result, None
    training = {"command": command or " ".join(sys.argv), "labels": str(labels_dir), "data": str(data_path),
                "train_config": asdict(train_cfg), "steps": result.step, "seconds": round(result.seconds, 1),
                "final_loss": result.final_loss}
    return result, save_gap_bundle(bundle_out, trainer.ema, planner.bundle_id, training, kind=DISCRIMINATOR_KIND)
