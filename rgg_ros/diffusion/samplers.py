"""One reverse step of each sampler, and the timestep lists they walk along."""
from __future__ import annotations

import math

import numpy as np
import torch


def ddim_timesteps(n_timesteps: int, n_steps: int, t_start: int | None = None) -> list[int]:
    """n_steps integer steps evenly spaced from t_start (default T-1) down to 0, both included."""
    t_start = n_timesteps - 1 if t_start is None else int(t_start)
    if not 0 <= t_start < n_timesteps:
        raise ValueError(f"t_start {t_start} is outside [0, {n_timesteps})")
    if not 1 <= n_steps <= t_start + 1:
        raise ValueError(f"n_steps {n_steps} must be in [1, t_start + 1 = {t_start + 1}]")
    if n_steps == 1:
        return [t_start]  # one jump from t_start straight to the clean plan
    steps = np.round(np.linspace(t_start, 0, n_steps)).astype(int).tolist()
    # spacing is >= 1, so rounding cannot merge neighbours; keep the check as the contract
    assert all(a > b for a, b in zip(steps, steps[1:])), steps
    return steps


def ddpm_step(mean: torch.Tensor, log_variance: torch.Tensor, t: int,
              noise: torch.Tensor | None) -> torch.Tensor:
    """Ancestral sample x_{t-1} = mu + exp(0.5 log var) z (DDPM Alg. 2 line 4); z = 0 at t == 0."""
    if t == 0 or noise is None:
        return mean
    return mean + (0.5 * log_variance).exp() * noise


def ddim_step(x0: torch.Tensor, eps: torch.Tensor, alpha_bar_t: float, alpha_bar_prev: float,
              eta: float, noise: torch.Tensor | None) -> torch.Tensor:
    """DDIM eq. 12: sqrt(abar') x0 + sqrt(1 - abar' - s^2) eps + s z, with s from eq. 16 times eta."""
    sigma = eta * math.sqrt((1 - alpha_bar_prev) / (1 - alpha_bar_t)
                            * (1 - alpha_bar_t / alpha_bar_prev))
    direction = math.sqrt(max(1 - alpha_bar_prev - sigma ** 2, 0.0))
    out = math.sqrt(alpha_bar_prev) * x0 + direction * eps
    if sigma > 0:
        if noise is None:
            raise ValueError("eta > 0 needs noise")
        out = out + sigma * noise
    return out
