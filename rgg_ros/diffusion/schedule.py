"""The DDPM noise schedule and the closed-form quantities derived from it (Ho et al. 2020)."""
from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn


def cosine_beta_schedule(n_timesteps: int, s: float = 0.008) -> torch.Tensor:
    """Cosine schedule, Nichol & Dhariwal 2021 eq. 17: abar(t) = f(t)/f(0), f = cos^2(...)."""
    if n_timesteps < 1:
        raise ValueError(f"n_timesteps must be >= 1, got {n_timesteps}")
    steps = np.arange(n_timesteps + 1, dtype=np.float64) / n_timesteps
    f = np.cos((steps + s) / (1 + s) * math.pi * 0.5) ** 2
    alphas_cumprod = f / f[0]
    betas = 1.0 - alphas_cumprod[1:] / alphas_cumprod[:-1]
    # 0.999 keeps the last step from destroying the signal with beta = 1 (their sec. 3.2)
    return torch.tensor(np.clip(betas, 0.0, 0.999), dtype=torch.float32)


def extract(buffer: torch.Tensor, t: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """Diffuser's extract: buffer[t] per batch element, shaped to broadcast against `like`."""
    return buffer.gather(0, t).reshape(t.shape[0], *([1] * (like.dim() - 1)))


class NoiseSchedule(nn.Module):
    """Buffers of one beta schedule (derived from the config, so not saved with the weights)."""

    def __init__(self, betas: torch.Tensor):
        super().__init__()
        # derived in float64: 1 - abar is tiny at t = 0 and float32 cumprods lose it
        b = betas.double()
        alphas = 1.0 - b
        ac = torch.cumprod(alphas, dim=0)
        ac_prev = torch.cat([torch.ones(1, dtype=ac.dtype), ac[:-1]])
        post_var = b * (1.0 - ac_prev) / (1.0 - ac)
        derived = {
            "betas": b,
            "alphas_cumprod": ac,
            "alphas_cumprod_prev": ac_prev,
            "sqrt_alphas_cumprod": ac.sqrt(),
            "sqrt_one_minus_alphas_cumprod": (1.0 - ac).sqrt(),
            "sqrt_recip_alphas_cumprod": (1.0 / ac).sqrt(),
            "sqrt_recipm1_alphas_cumprod": (1.0 / ac - 1.0).sqrt(),
            "posterior_variance": post_var,
            # the posterior variance is 0 at t = 0; clip before the log as Diffuser does
            "posterior_log_variance_clipped": post_var.clamp(min=1e-20).log(),
            "posterior_mean_coef1": b * ac_prev.sqrt() / (1.0 - ac),
            "posterior_mean_coef2": (1.0 - ac_prev) * alphas.sqrt() / (1.0 - ac),
        }
        for name, value in derived.items():
            self.register_buffer(name, value.float(), persistent=False)

    @property
    def n_timesteps(self) -> int:
        return self.betas.shape[0]

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """Forward process q(x_t | x_0), DDPM eq. 4: sqrt(abar_t) x0 + sqrt(1 - abar_t) noise."""
        return (extract(self.sqrt_alphas_cumprod, t, x0) * x0
                + extract(self.sqrt_one_minus_alphas_cumprod, t, x0) * noise)

    def predict_start_from_noise(self, x_t: torch.Tensor, t: torch.Tensor,
                                 noise: torch.Tensor) -> torch.Tensor:
        """x0 from x_t and eps, DDPM eq. 4 inverted: x0 = x_t / sqrt(abar) - sqrt(1/abar - 1) eps."""
        return (extract(self.sqrt_recip_alphas_cumprod, t, x_t) * x_t
                - extract(self.sqrt_recipm1_alphas_cumprod, t, x_t) * noise)

    def predict_noise_from_start(self, x_t: torch.Tensor, t: torch.Tensor,
                                 x0: torch.Tensor) -> torch.Tensor:
        """eps from x_t and x0, DDPM eq. 4 solved for eps (DDIM eq. 12's predicted noise)."""
        return ((extract(self.sqrt_recip_alphas_cumprod, t, x_t) * x_t - x0)
                / extract(self.sqrt_recipm1_alphas_cumprod, t, x_t))

    def q_posterior(self, x0: torch.Tensor, x_t: torch.Tensor, t: torch.Tensor):
        """Posterior q(x_{t-1} | x_t, x_0), DDPM eqs. 6-7: (mean, variance, clipped log variance)."""
        mean = (extract(self.posterior_mean_coef1, t, x_t) * x0
                + extract(self.posterior_mean_coef2, t, x_t) * x_t)
        return (mean, extract(self.posterior_variance, t, x_t),
                extract(self.posterior_log_variance_clipped, t, x_t))

    def alpha_bar(self, t: int) -> float:
        """abar_t, with abar_{-1} = 1: the clean end point that DDIM's last step jumps to."""
        return 1.0 if t < 0 else float(self.alphas_cumprod[t])

    def sigma(self, t: int | torch.Tensor):
        """VE-equivalent noise scale of step t, sqrt(1 - abar_t) / sqrt(abar_t) (paper, Prop. 1)."""
        if isinstance(t, torch.Tensor):
            return self.sqrt_recipm1_alphas_cumprod[t]
        return float(self.sqrt_recipm1_alphas_cumprod[t])
