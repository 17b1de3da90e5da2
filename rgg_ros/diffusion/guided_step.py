"""Gradient guidance applied before a denoising step (Diffuser's n_step_guided_p_sample)."""
from __future__ import annotations

from typing import Protocol

import torch

from rgg_ros.diffusion.conditioning import Conditions, apply_conditioning


class Guide(Protocol):
    """What the sampler needs from a guide: a score per plan and its gradient w.r.t. the plan."""

    n_guide_steps: int   # gradient steps before each denoising step (Diffuser: 2)
    t_stopgrad: int      # no guidance at steps t < t_stopgrad (Diffuser: 2)
    scale: float         # step size on top of the posterior variance

    def gradients(self, x: torch.Tensor, cond: Conditions,
                  t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(value (B,), d value / d x (B, H, C)) at the plan x and step t."""
        ...


def guided_update(x: torch.Tensor, cond: Conditions, t: torch.Tensor, guide: Guide,
                  posterior_variance: torch.Tensor, action_dim: int):
    """Diffuser's n_step_guided_p_sample, paper eq. "conditional diffusion process" (mu + Sigma g).

    Repeats n_guide_steps times: x += scale * Sigma_t * grad, zero grad where t < t_stopgrad.

    posterior_variance is Sigma_t shaped to broadcast against x. Returns (x, last guide values),
    values None when no row is guided at this step.
    """
    values = None
    stop = (t < guide.t_stopgrad).reshape(-1, *([1] * (x.dim() - 1)))
    if bool(stop.all()):   # every gradient would be zeroed: the same x, without computing them
        return x, None
    for _ in range(guide.n_guide_steps):
        # the sampler runs under no_grad; the guide needs a graph from its own input
        with torch.enable_grad():
            values, grad = guide.gradients(x.detach(), cond, t)
        grad = torch.where(stop, torch.zeros_like(grad), grad.detach())
        x = x + guide.scale * posterior_variance * grad
        x = apply_conditioning(x, cond, action_dim)
    return x, None if values is None else values.detach()
