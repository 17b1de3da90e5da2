"""Diffuser's GaussianDiffusion: training loss and the one reverse-diffusion loop every planner uses.

Trajectories are (B, H, action_dim + observation_dim), actions first, as in Diffuser; action_dim
may be 0 for observation-only plans (Maze2D).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch
from torch import nn

from rgg_ros.diffusion.cancellation import raise_if_cancelled
from rgg_ros.diffusion.conditioning import Conditions, apply_conditioning
from rgg_ros.diffusion.guided_step import Guide, guided_update
from rgg_ros.diffusion.noise import standard_normal, uniform_timesteps
from rgg_ros.diffusion.samplers import ddim_step, ddim_timesteps, ddpm_step
from rgg_ros.diffusion.schedule import NoiseSchedule, cosine_beta_schedule, extract
from rgg_ros.diffusion.weighted_loss import diffuser_loss_weights, weighted_mse

from rgg_ros.planner_config import SAMPLERS  # noqa: E402  (one list of names)


@dataclass(frozen=True)
class DiffusionConfig:
    n_timesteps: int = 64          # T; Diffuser: 64 (U-Maze), 256 (Medium, Large), 20 (locomotion)
    predict_epsilon: bool = False  # Diffuser predicts x0 for both Maze2D and locomotion
    clip_denoised: bool = True     # clip predicted x0 to [-1, 1] (right for LimitsNormalizer data)
    action_weight: float = 10.0    # loss weight of the first action (the one executed)
    loss_discount: float = 1.0     # loss weight discount**h over the horizon

    def __post_init__(self):
        if self.n_timesteps < 1:
            raise ValueError(f"n_timesteps must be >= 1, got {self.n_timesteps}")

    @classmethod
    def from_dict(cls, d: dict) -> "DiffusionConfig":
        return cls(**d)


class GaussianDiffusion(nn.Module):
    """A denoiser, a cosine noise schedule and inpainting conditions (Diffuser, Janner et al. 2022)."""

    def __init__(self, model: nn.Module, horizon: int, observation_dim: int, action_dim: int,
                 cfg: DiffusionConfig = DiffusionConfig()):
        super().__init__()
        self.model = model
        self.horizon = horizon
        self.observation_dim = observation_dim
        self.action_dim = action_dim
        self.transition_dim = observation_dim + action_dim
        self.cfg = cfg
        for name, expected in (("transition_dim", self.transition_dim), ("horizon", horizon)):
            got = getattr(model, name, expected)
            if got != expected:
                raise ValueError(f"model {name} is {got}, the diffusion expects {expected}")
        self.schedule = NoiseSchedule(cosine_beta_schedule(cfg.n_timesteps))
        # derived from the config like the schedule, so kept out of the saved weights
        self.register_buffer("loss_weights", diffuser_loss_weights(
            horizon, action_dim, observation_dim, cfg.action_weight, cfg.loss_discount),
            persistent=False)

    @property
    def n_timesteps(self) -> int:
        return self.cfg.n_timesteps

    def apply_conditioning(self, x: torch.Tensor, cond: Conditions) -> torch.Tensor:
        """Inpainting (Diffuser sec. 3.4): observations at the conditioned indices, new tensor."""
        return apply_conditioning(x, cond, self.action_dim)

    # ---------------------------------------------------------------- training
    def loss(self, x0: torch.Tensor, cond: Conditions,
             generator: torch.Generator | None = None) -> tuple[torch.Tensor, dict]:
        """Diffuser's p_losses: weighted MSE to x0 (or to eps, paper eq. loss) at t ~ U{0..T-1}."""
        t = uniform_timesteps(x0.shape[0], self.n_timesteps, x0.device, generator)
        noise = standard_normal(x0.shape, x0, generator)
        x_t = self.apply_conditioning(self.schedule.q_sample(x0, t, noise), cond)
        pred = self.model(x_t, t)
        if self.cfg.predict_epsilon:
            target = noise
        else:
            # the conditioned entries are known, so they carry no error to learn from
            pred = self.apply_conditioning(pred, cond)
            target = x0
        return weighted_mse(pred, target, self.loss_weights, self.action_dim)

    # ---------------------------------------------------------------- one reverse step
    def predict_start(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """The model's estimate of x0 at (x_t, t), clipped to [-1, 1] when clip_denoised."""
        out = self.model(x, t)
        x0 = (self.schedule.predict_start_from_noise(x, t, out)
              if self.cfg.predict_epsilon else out)
        return x0.clamp(-1.0, 1.0) if self.cfg.clip_denoised else x0

    def p_mean_variance(self, x: torch.Tensor, cond: Conditions, t: torch.Tensor):
        """p(x_{t-1} | x_t) = q(x_{t-1} | x_t, x0_hat), DDPM eq. 7: (mean, variance, log variance).

        cond is unused by the denoiser itself (conditions enter by inpainting); kept for Diffuser's
        signature so guides and samplers can pass it through.
        """
        return self.schedule.q_posterior(self.predict_start(x, t), x, t)

    # ---------------------------------------------------------------- the sampling loop
    @torch.no_grad()
    def denoise(self, x: torch.Tensor, cond: Conditions, timesteps: Sequence[int],
                sampler: str = "ddpm", generator: torch.Generator | None = None,
                guide: Guide | None = None, eta: float = 0.0, return_values: bool = False):
        """Reverse diffusion from x at timesteps[0] to x0 (Diffuser's p_sample_loop / DDIM).

        x may be pure noise at T-1 or a partially noised plan at any t_start = timesteps[0]. ddpm
        needs consecutive steps down to 0; ddim takes any descending list and jumps from its last
        entry to the clean plan. With a guide, Diffuser's guided update precedes every step.
        """
        steps = self._check_timesteps(timesteps, sampler)
        values = None
        x = self.apply_conditioning(x, cond)
        for i, step in enumerate(steps):
            raise_if_cancelled()   # a plan abandoned by its caller stops here (rgg_ros.diffusion.cancellation)
            t = torch.full((x.shape[0],), step, dtype=torch.long, device=x.device)
            if guide is not None:
                variance = extract(self.schedule.posterior_variance, t, x)
                x, step_values = guided_update(x, cond, t, guide, variance, self.action_dim)
                values = values if step_values is None else step_values
            if sampler == "ddpm":
                mean, _, log_variance = self.p_mean_variance(x, cond, t)
                noise = standard_normal(x.shape, x, generator) if step > 0 else None
                x = ddpm_step(mean, log_variance, step, noise)
            else:
                prev = steps[i + 1] if i + 1 < len(steps) else -1
                x0 = self.predict_start(x, t)
                eps = self.schedule.predict_noise_from_start(x, t, x0)
                noise = standard_normal(x.shape, x, generator) if eta > 0 and prev >= 0 else None
                x = ddim_step(x0, eps, self.schedule.alpha_bar(step), self.schedule.alpha_bar(prev),
                              eta if prev >= 0 else 0.0, noise)
            x = self.apply_conditioning(x, cond)
        return (x, values) if return_values else x

    def sample(self, cond: Conditions, batch_size: int, sampler: str = "ddpm",
               n_steps: int | None = None, generator: torch.Generator | None = None,
               guide: Guide | None = None, eta: float = 0.0, return_values: bool = False):
        """Plans from x_T ~ N(0, I): all T steps for ddpm, n_steps (default T) evenly spaced for ddim."""
        if sampler == "ddpm":
            if n_steps not in (None, self.n_timesteps):
                raise ValueError(f"ddpm walks all {self.n_timesteps} steps; n_steps={n_steps} "
                                 f"needs sampler='ddim'")
            timesteps = list(range(self.n_timesteps - 1, -1, -1))
        else:
            timesteps = self.ddim_timesteps(self.n_timesteps if n_steps is None else n_steps)
        shape = (batch_size, self.horizon, self.transition_dim)
        x = standard_normal(shape, self.schedule.betas, generator)
        return self.denoise(x, cond, timesteps, sampler=sampler, generator=generator, guide=guide,
                            eta=eta, return_values=return_values)

    def ddim_timesteps(self, n_steps: int, t_start: int | None = None) -> list[int]:
        """Descending list of n_steps steps from t_start (default T-1) to 0, both ends included."""
        return ddim_timesteps(self.n_timesteps, n_steps, t_start)

    def _check_timesteps(self, timesteps: Sequence[int], sampler: str) -> list[int]:
        if sampler not in SAMPLERS:
            raise ValueError(f"unknown sampler {sampler!r}; expected one of {SAMPLERS}")
        steps = [int(s) for s in timesteps]
        if not steps:
            raise ValueError("timesteps is empty")
        if not all(0 <= s < self.n_timesteps for s in steps):
            raise ValueError(f"timesteps must lie in [0, {self.n_timesteps}), got {steps}")
        if not all(a > b for a, b in zip(steps, steps[1:])):
            raise ValueError(f"timesteps must be strictly descending, got {steps}")
        if sampler == "ddpm" and (steps[-1] != 0 or steps[0] - steps[-1] != len(steps) - 1):
            raise ValueError(f"ddpm steps one at a time down to 0, got {steps}; "
                             f"use sampler='ddim' for sparse steps")
        return steps
