"""Diffuser's weighted reconstruction loss (diffuser/models/helpers.py, WeightedLoss)."""
from __future__ import annotations

import torch


def diffuser_loss_weights(horizon: int, action_dim: int, observation_dim: int,
                          action_weight: float, discount: float) -> torch.Tensor:
    """Diffuser's get_loss_weights: (H, C) weights, discount**h over time, first action boosted."""
    discounts = discount ** torch.arange(horizon, dtype=torch.float64)
    # normalized to mean 1 so the discount changes emphasis, not the loss scale
    discounts = discounts / discounts.mean()
    weights = discounts[:, None].repeat(1, action_dim + observation_dim)
    # the first action is the one executed, so it gets its own weight
    weights[0, :action_dim] = action_weight
    return weights.float()


def weighted_mse(pred: torch.Tensor, target: torch.Tensor, weights: torch.Tensor,
                 action_dim: int) -> tuple[torch.Tensor, dict]:
    """Diffuser's WeightedL2: mean of weights * (pred - target)^2; info has the unweighted a0 loss."""
    err = (pred - target) ** 2
    loss = (err * weights).mean()
    info = {}
    if action_dim > 0:
        info["a0_loss"] = err[:, 0, :action_dim].mean().detach()
    return loss, info
