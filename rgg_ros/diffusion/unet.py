"""Diffuser's temporal U-Net: the denoiser that maps a noisy trajectory and its step to a prediction."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from rgg_ros.diffusion.small_batch_conv import Conv1d
from rgg_ros.diffusion.traced_inference import TracedInference
from rgg_ros.diffusion.unet_blocks import (Conv1dBlock, Downsample1d, ResidualTemporalBlock,
                                           SinusoidalPosEmb, Upsample1d)


@dataclass(frozen=True)
class UNetConfig:
    dim: int = 32                     # channels at the first level and size of the time embedding
    dim_mults: tuple = (1, 2, 4)      # channel multiplier per level; each level but the last halves H
    kernel_size: int = 5              # temporal kernel of every Conv1dBlock
    groups: int = 8                   # GroupNorm groups; must divide every level's channel count

    def __post_init__(self):
        # JSON turns the tuple into a list; keep the dataclass hashable and comparable either way
        object.__setattr__(self, "dim_mults", tuple(int(m) for m in self.dim_mults))
        if not self.dim_mults:
            raise ValueError("dim_mults must name at least one level")
        if self.kernel_size % 2 != 1:
            raise ValueError(f"kernel_size must be odd to keep the horizon, got {self.kernel_size}")
        for m in self.dim_mults:
            if (self.dim * m) % self.groups != 0:
                raise ValueError(f"groups={self.groups} does not divide level channels "
                                 f"{self.dim}*{m}={self.dim * m}")

    @classmethod
    def from_dict(cls, d: dict) -> "UNetConfig":
        return cls(**d)

    @property
    def n_downsamples(self) -> int:
        return len(self.dim_mults) - 1


class TemporalUNet(TracedInference, nn.Module):
    """Temporal U-Net of Diffuser (Janner et al. 2022, fig. A1): (B, H, C), (B,) -> (B, H, C).

    ``forward`` is ``forward_eager``, through a trace when ``traced_inference`` is on."""

    def __init__(self, transition_dim: int, horizon: int, cfg: UNetConfig = UNetConfig()):
        super().__init__()
        factor = 2 ** cfg.n_downsamples
        if horizon % factor != 0:
            raise ValueError(f"horizon {horizon} is not divisible by 2**(len(dim_mults)-1) = {factor} "
                             f"(dim_mults={cfg.dim_mults}); skip connections would not line up")
        self.transition_dim = transition_dim
        self.horizon = horizon
        self.cfg = cfg

        dims = [transition_dim, *(cfg.dim * m for m in cfg.dim_mults)]
        in_out = list(zip(dims[:-1], dims[1:]))
        n_levels = len(in_out)

        def block(c_in: int, c_out: int) -> ResidualTemporalBlock:
            return ResidualTemporalBlock(c_in, c_out, cfg.dim, cfg.kernel_size, cfg.groups)

        self.time_mlp = nn.Sequential(
            SinusoidalPosEmb(cfg.dim),
            nn.Linear(cfg.dim, cfg.dim * 4),
            nn.Mish(),
            nn.Linear(cfg.dim * 4, cfg.dim),
        )
        self.downs = nn.ModuleList([
            nn.ModuleList([
                block(c_in, c_out),
                block(c_out, c_out),
                Downsample1d(c_out) if level < n_levels - 1 else nn.Identity(),
            ])
            for level, (c_in, c_out) in enumerate(in_out)
        ])
        mid_dim = dims[-1]
        self.mid_block1 = block(mid_dim, mid_dim)
        self.mid_block2 = block(mid_dim, mid_dim)
        # One up level per down-sampling: each concatenates the skip of its resolution, then
        # upsamples. (Diffuser's `is_last` test on this loop never fires, so every up level
        # upsamples; that is what brings the horizon back to H.)
        self.ups = nn.ModuleList([
            nn.ModuleList([
                block(c_out * 2, c_in),
                block(c_in, c_in),
                Upsample1d(c_in),
            ])
            for c_in, c_out in reversed(in_out[1:])
        ])
        first_dim = dims[1]  # equals cfg.dim for Diffuser's dim_mults, which start at 1
        self.final_conv = nn.Sequential(
            Conv1dBlock(first_dim, first_dim, cfg.kernel_size, cfg.groups),
            Conv1d(first_dim, transition_dim, 1),
        )

    def _down(self, x: torch.Tensor, t: torch.Tensor):
        """Time MLP and down path; returns (mid input, skips, time embedding), channels-first."""
        t_emb = self.time_mlp(t)
        h = x.transpose(1, 2)
        skips = []
        for resnet, resnet2, downsample in self.downs:
            h = resnet2(resnet(h, t_emb), t_emb)
            skips.append(h)
            h = downsample(h)
        return h, skips, t_emb

    def encode(self, x: torch.Tensor, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Down path only: (features entering mid_block1 (B, C_mid, H_mid), time embedding (B, dim))."""
        h, _, t_emb = self._down(x, t)
        return h, t_emb

    def forward_eager(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        h, skips, t_emb = self._down(x, t)
        h = self.mid_block2(self.mid_block1(h, t_emb), t_emb)
        for resnet, resnet2, upsample in self.ups:
            h = torch.cat((h, skips.pop()), dim=1)
            h = upsample(resnet2(resnet(h, t_emb), t_emb))
        return self.final_conv(h).transpose(1, 2)
