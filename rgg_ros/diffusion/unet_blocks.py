"""Building blocks of Diffuser's temporal U-Net (jannerm/diffuser, models/helpers.py, temporal.py).

Tensors inside the U-Net are channels-first, (B, C, H), because that is what Conv1d wants; the
U-Net itself converts from and to the planner's (B, H, C) layout.
"""
from __future__ import annotations

import math

import torch
from torch import nn

from rgg_ros.diffusion.small_batch_conv import Conv1d, ConvTranspose1d


class SinusoidalPosEmb(nn.Module):
    """Transformer-style sinusoidal embedding of the diffusion step (Vaswani et al., sec. 3.5)."""

    def __init__(self, dim: int):
        super().__init__()
        # half sines, half cosines, and the frequency ladder divides by (half - 1)
        if dim % 2 != 0 or dim < 4:
            raise ValueError(f"time embedding size must be even and >= 4, got {dim}")
        self.dim = dim

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        rate = math.log(10000) / (half - 1)
        freqs = torch.exp(torch.arange(half, device=t.device, dtype=torch.float32) * -rate)
        angles = t.float()[:, None] * freqs[None, :]
        return torch.cat((angles.sin(), angles.cos()), dim=-1)


class Conv1dBlock(nn.Module):
    """Conv1d -> GroupNorm -> Mish; 'same' padding keeps the horizon length."""

    def __init__(self, in_channels: int, out_channels: int, kernel_size: int, groups: int):
        super().__init__()
        self.block = nn.Sequential(
            Conv1d(in_channels, out_channels, kernel_size, padding=kernel_size // 2),
            nn.GroupNorm(groups, out_channels),
            nn.Mish(),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.block(x)


class ResidualTemporalBlock(nn.Module):
    """Two Conv1dBlocks with the time features added after the first, plus a residual path."""

    def __init__(self, in_channels: int, out_channels: int, embed_dim: int, kernel_size: int,
                 groups: int):
        super().__init__()
        self.blocks = nn.ModuleList([
            Conv1dBlock(in_channels, out_channels, kernel_size, groups),
            Conv1dBlock(out_channels, out_channels, kernel_size, groups),
        ])
        self.time_mlp = nn.Sequential(nn.Mish(), nn.Linear(embed_dim, out_channels))
        # a 1x1 conv only where the channel count changes, as in Diffuser
        self.residual_conv = (Conv1d(in_channels, out_channels, 1)
                              if in_channels != out_channels else nn.Identity())

    def forward(self, x: torch.Tensor, t_emb: torch.Tensor) -> torch.Tensor:
        # time features are per channel, broadcast over the horizon
        out = self.blocks[0](x) + self.time_mlp(t_emb)[:, :, None]
        out = self.blocks[1](out)
        return out + self.residual_conv(x)


class Downsample1d(nn.Module):
    """Halves the horizon with a strided convolution."""

    def __init__(self, channels: int):
        super().__init__()
        self.conv = Conv1d(channels, channels, 3, stride=2, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)


class Upsample1d(nn.Module):
    """Doubles the horizon with a transposed convolution."""

    def __init__(self, channels: int):
        super().__init__()
        self.conv = ConvTranspose1d(channels, channels, 4, stride=2, padding=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)
