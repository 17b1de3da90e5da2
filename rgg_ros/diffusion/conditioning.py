"""Conditioning by inpainting (Diffuser sec. 3.4): known states overwrite the plan at their indices."""
from __future__ import annotations

import torch

# {time index in the horizon: observation (B, observation_dim) or (1, observation_dim)}
Conditions = dict[int, torch.Tensor]


def apply_conditioning(x: torch.Tensor, cond: Conditions, action_dim: int) -> torch.Tensor:
    """Diffuser's apply_conditioning: x[:, i, action_dim:] = cond[i]; returns a new tensor."""
    if not cond:
        return x
    # write into a copy: the caller's x is untouched and autograd sees an ordinary copy-then-assign,
    # so gradients flow to the free entries and are zero at the conditioned ones
    out = x.clone()
    obs_dim = x.shape[-1] - action_dim
    for index, value in cond.items():
        if value.shape[-1] != obs_dim:
            raise ValueError(f"condition at index {index} has {value.shape[-1]} dims, "
                             f"the plan has {obs_dim} observation dims")
        out[:, index, action_dim:] = value.to(dtype=x.dtype, device=x.device)
    return out
