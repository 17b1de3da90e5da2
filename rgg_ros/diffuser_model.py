"""Build a Diffuser (temporal U-Net + Gaussian diffusion) from its config, and its conditions."""
from __future__ import annotations

import torch

from rgg_ros.diffusion.gaussian_diffusion import GaussianDiffusion
from rgg_ros.diffusion.unet import TemporalUNet
from rgg_ros.model_config import DiffuserConfig


def build_diffusion(cfg: DiffuserConfig) -> GaussianDiffusion:
    unet = TemporalUNet(cfg.transition_dim, cfg.knots, cfg.unet)
    return GaussianDiffusion(unet, cfg.knots, cfg.observation_dim, cfg.action_dim, cfg.diffusion)


def inpainting_conditions(x0: torch.Tensor, action_dim: int = 0) -> dict[int, torch.Tensor]:
    """Diffuser's maze2d conditions: the first state at index 0 and the last state at H-1."""
    obs = x0[..., action_dim:]
    return {0: obs[:, 0], x0.shape[1] - 1: obs[:, -1]}


def conditions_at(x0: torch.Tensor, knots, action_dim: int = 0) -> dict[int, torch.Tensor]:
    """The conditions a plan was drawn with, read back from it: its states at ``knots`` (a domain's
    ``condition_knots(K).values()``: Maze2D start and goal, locomotion the start only)."""
    obs = x0[..., action_dim:]
    return {int(k): obs[:, int(k)] for k in knots}
