"""Restoration Gap Guidance (eq. rgg) and its attribution-regularized form RGG+ (eq. rgg+).

Both enter the sampler through Diffuser's guided update (``rgg_ros.diffusion.guided_step``): before
each denoising step, tau <- tau + alpha * Sigma_t * grad_tau objective, ``n_guide_steps`` times,
with no guidance below ``t_stopgrad``. Maze2D has no value function, so J = 0 there.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from rgg_ros.guidance.attribution import ATTRIBUTIONS, attribution_map, attribution_tv
from rgg_ros.guidance.restoration_gap import free_knots

TV_MODES = ("first_order", "exact")
# Which knots the TV of the attribution map runs over. "all" is the paper's ||nabla M||. The maps
# of our gap predictors peak at the inpainted start and goal knots (results/attribution), which
# inpainting overwrites after every step, so "free" leaves them out of the TV.
TV_KNOTS = ("all", "free")
# Where G is read for the gradient. "noisy": G(tau^t, t), the paper's (trained on q(tau^t | tau^0)).
# "denoised" (a deviation): G(x0_hat(tau^t), 0) with the gradient taken through the diffusion
# model's own estimate of the clean plan (as universal / DPS guidance do), so the step follows
# what the denoiser can turn into a plan rather than the predictor's own input space.
GRAD_AT = ("noisy", "denoised")


@dataclass
class RGGConfig:
    """The paper's Maze2D defaults (its hyperparameter table): alpha 0.05, beta 1, lambda 3 (Large)."""

    alpha: float = 0.05          # scales the whole guidance (the sampler's guide scale)
    beta: float = 1.0            # weight of the restoration gap term
    lam: float = 0.0             # lambda of the attribution TV term; > 0 makes it RGG+
    attribution: str = "gradcam"
    tv_mode: str = "first_order"  # official code's first-order TV gradient, or "exact"
    tv_knots: str = "all"        # TV over "all" knots (paper) or the "free" (not inpainted) ones
    n_guide_steps: int = 2       # Diffuser's value-guidance defaults
    t_stopgrad: int = 2
    grad_at: str = "noisy"       # "noisy" (paper) or "denoised" (see GRAD_AT)

    def __post_init__(self):
        if self.attribution not in ATTRIBUTIONS:
            raise ValueError(f"unknown attribution {self.attribution!r}; expected one of {ATTRIBUTIONS}")
        if self.tv_mode not in TV_MODES:
            raise ValueError(f"unknown tv_mode {self.tv_mode!r}; expected one of {TV_MODES}")
        if self.tv_knots not in TV_KNOTS:
            raise ValueError(f"unknown tv_knots {self.tv_knots!r}; expected one of {TV_KNOTS}")
        if self.grad_at not in GRAD_AT:
            raise ValueError(f"unknown grad_at {self.grad_at!r}; expected one of {GRAD_AT}")
        if self.grad_at == "denoised" and self.lam > 0:
            raise ValueError("grad_at='denoised' is implemented for RGG only (lam 0), not RGG+")
        for name in ("alpha", "beta", "lam"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    def to_dict(self) -> dict:
        return asdict(self)


def rgg_objective(gap: torch.Tensor, beta: float, value: torch.Tensor | None = None) -> torch.Tensor:
    """J - beta G of eq. rgg (alpha is applied by the sampler as the guide scale)."""
    return (0.0 if value is None else value) - beta * gap


def rgg_plus_objective(gap: torch.Tensor, tv: torch.Tensor, beta: float, lam: float,
                       value: torch.Tensor | None = None) -> torch.Tensor:
    """J - beta G - lambda ||nabla M|| of eq. rgg+."""
    return rgg_objective(gap, beta, value) - lam * tv


class RGGGuide:
    """The guide object the sampler calls: objective values and their gradient w.r.t. the plan."""

    def __init__(self, predictor, cfg: RGGConfig, diffusion=None):
        if cfg.grad_at == "denoised" and diffusion is None:
            raise ValueError("grad_at='denoised' needs the diffusion model whose x0 estimate G reads")
        self.predictor = predictor
        self.diffusion = diffusion
        self.cfg = cfg
        self.scale = cfg.alpha
        self.n_guide_steps = cfg.n_guide_steps
        self.t_stopgrad = cfg.t_stopgrad

    def gradients(self, x: torch.Tensor, cond, t: torch.Tensor):
        x = x.detach().requires_grad_(True)
        if self.cfg.lam > 0:
            m, gap = attribution_map(self.predictor, x, t, self.cfg.attribution,
                                     create_graph=self.cfg.tv_mode == "exact")
            if self.cfg.tv_knots == "free":
                m = m[:, free_knots(m.shape[1], cond).to(m.device)]
            objective = rgg_plus_objective(gap, attribution_tv(m), self.cfg.beta, self.cfg.lam)
        elif self.cfg.grad_at == "denoised":
            x0 = self.diffusion.apply_conditioning(self.diffusion.predict_start(x, t), cond)
            objective = rgg_objective(self.predictor(x0, torch.zeros_like(t)), self.cfg.beta)
        else:
            objective = rgg_objective(self.predictor(x, t), self.cfg.beta)
        (grad,) = torch.autograd.grad(objective.sum(), x)
        return objective.detach(), grad
