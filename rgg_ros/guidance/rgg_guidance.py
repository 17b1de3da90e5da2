"""Restoration Gap Guidance (eq. rgg) and its attribution-regularized form RGG+ (eq. rgg+).

Both enter the sampler through Diffuser's guided update (``rgg_ros.diffusion.guided_step``): before
each denoising step, tau <- tau + alpha * Sigma_t * grad_tau objective, ``n_guide_steps`` times,
with no guidance below ``t_stopgrad``. Maze2D has no value function, so J = 0 there; on a value
domain (locomotion) J is the value function J_phi(tau^t, t) read at the same noisy plan.
"""
from __future__ import annotations

import torch

from rgg_ros.guidance.attribution import attribution_map, attribution_tv, saliency_tv_gradient
from rgg_ros.guidance.restoration_gap import free_knots
from rgg_ros.planner_config import FINITE_DIFFERENCE_TV, GuidanceConfig


def rgg_objective(gap: torch.Tensor, beta: float, value: torch.Tensor | None = None) -> torch.Tensor:
    """J - beta G of eq. rgg (alpha is applied by the sampler as the guide scale)."""
    return (0.0 if value is None else value) - beta * gap


def rgg_plus_objective(gap: torch.Tensor, tv: torch.Tensor, beta: float, lambda_: float,
                       value: torch.Tensor | None = None) -> torch.Tensor:
    """J - beta G - lambda ||nabla M|| of eq. rgg+."""
    return rgg_objective(gap, beta, value) - lambda_ * tv


class RGGGuide:
    """The guide object the sampler calls: objective values and their gradient w.r.t. the plan."""

    def __init__(self, predictor, cfg: GuidanceConfig, lambda_: float = 0.0, diffusion=None, value_function=None):
        """``lambda_`` > 0 makes it RGG+ (``cfg.lambda_`` is the configured value; plain RGG passes 0);
        ``value_function``: J of the objective (None: J = 0, Maze2D)."""
        if cfg.grad_at == "denoised" and diffusion is None:
            raise ValueError("grad_at='denoised' needs the diffusion model whose x0 estimate G reads")
        if cfg.grad_at == "denoised" and lambda_ > 0:
            raise ValueError("grad_at='denoised' is implemented for RGG only (lambda 0), not RGG+")
        self.predictor = predictor
        self.value_function = value_function
        self.diffusion = diffusion
        self.cfg = cfg
        self.lambda_ = float(lambda_)
        self.scale = cfg.alpha
        self.n_guide_steps = cfg.n_guide_steps
        self.t_stopgrad = cfg.t_stopgrad

    def value(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor | None:
        return None if self.value_function is None else self.value_function(x, t)

    def gradients(self, x: torch.Tensor, cond, t: torch.Tensor):
        x = x.detach().requires_grad_(True)
        if self.lambda_ > 0 and self.cfg.tv_mode in FINITE_DIFFERENCE_TV:
            return self._rgg_plus_by_finite_difference(x, cond, t)
        if self.lambda_ > 0:
            m, gap = attribution_map(self.predictor, x, t, self.cfg.attribution,
                                     create_graph=self.cfg.tv_mode == "exact")
            knots = self._tv_knots(x, cond)
            if knots is not None:
                m = m[:, knots]
            objective = rgg_plus_objective(gap, attribution_tv(m), self.cfg.beta, self.lambda_, self.value(x, t))
        elif self.cfg.grad_at == "denoised":
            x0 = self.diffusion.apply_conditioning(self.diffusion.predict_start(x, t), cond)
            objective = rgg_objective(self.predictor(x0, torch.zeros_like(t)), self.cfg.beta, self.value(x, t))
        else:
            objective = rgg_objective(self.predictor(x, t), self.cfg.beta, self.value(x, t))
        (grad,) = torch.autograd.grad(objective.sum(), x)
        return objective.detach(), grad

    def attribution_tv_of_plans(self, x: torch.Tensor, condition_knots) -> torch.Tensor:
        """||nabla M|| of finished plans (G read at t = 0, as the pick reads G), (N,), no graph."""
        t0 = torch.zeros(len(x), dtype=torch.long)
        with torch.enable_grad():
            m, _ = attribution_map(self.predictor, x.detach().requires_grad_(True), t0, self.cfg.attribution)
        knots = self._tv_knots(x, dict.fromkeys(condition_knots))
        return attribution_tv(m.detach() if knots is None else m.detach()[:, knots])

    def _tv_knots(self, x: torch.Tensor, cond) -> torch.Tensor | None:
        """The knots the attribution TV runs over (None: all)."""
        return free_knots(x.shape[1], cond).to(x.device) if self.cfg.tv_knots == "free" else None

    def _rgg_plus_by_finite_difference(self, x: torch.Tensor, cond, t: torch.Tensor):
        """eq. rgg+ with a saliency map, its TV and TV gradient by ``saliency_tv_gradient``."""
        gap = self.predictor(x, t)
        (grad_gap,) = torch.autograd.grad(gap.sum(), x)
        tv, tv_grad = saliency_tv_gradient(self.predictor, x, t, grad_gap, self._tv_knots(x, cond),
                                           central=self.cfg.tv_mode == "finite_difference")
        grad = -self.cfg.beta * grad_gap - self.lambda_ * tv_grad
        value = self.value(x, t)
        if value is not None:
            grad = grad + torch.autograd.grad(value.sum(), x)[0]
        return rgg_plus_objective(gap, tv, self.cfg.beta, self.lambda_, value).detach(), grad
