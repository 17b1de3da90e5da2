"""Seeded standard-normal draws, so that a torch.Generator alone fixes every sample."""
from __future__ import annotations

import torch


def standard_normal(shape, like: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    """N(0, I) of `shape` with like's dtype and device, drawn from `generator` when one is given."""
    if generator is None:
        return torch.randn(shape, dtype=like.dtype, device=like.device)
    # draw on the generator's device so a CPU generator gives the same numbers for a GPU model
    z = torch.randn(shape, generator=generator, dtype=like.dtype, device=generator.device)
    return z.to(like.device)


def uniform_timesteps(batch_size: int, n_timesteps: int, device: torch.device,
                      generator: torch.Generator | None) -> torch.Tensor:
    """Training steps t ~ U{0, ..., T-1}, one per batch element."""
    dev = generator.device if generator is not None else device
    t = torch.randint(0, n_timesteps, (batch_size,), generator=generator, device=dev)
    return t.to(device)
