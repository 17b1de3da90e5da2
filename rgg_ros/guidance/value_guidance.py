"""Value-guided sampling (Diffuser's ValueGuide, paper eq. "conditional diffusion process"):
before each denoising step tau <- tau + scale * Sigma_t * grad_tau J_phi(tau, t), ``n_guide_steps``
times, none below ``t_stopgrad``; the sampler applies scale and Sigma_t (``guided_update``)."""
from __future__ import annotations

import torch

from rgg_ros.planner_config import GuidanceConfig


def value_objective(value: torch.Tensor) -> torch.Tensor:
    """J of eq. "conditional diffusion process": the predicted return itself."""
    return value


class ValueGuide:
    """The guide object the sampler calls: J(tau^t, t) and its gradient w.r.t. the plan."""

    def __init__(self, value_function, cfg: GuidanceConfig):
        self.value_function = value_function
        self.scale = cfg.alpha
        self.n_guide_steps = cfg.n_guide_steps
        self.t_stopgrad = cfg.t_stopgrad

    def gradients(self, x: torch.Tensor, cond, t: torch.Tensor):
        x = x.detach().requires_grad_(True)
        objective = value_objective(self.value_function(x, t))
        (grad,) = torch.autograd.grad(objective.sum(), x)
        return objective.detach(), grad
