"""The gap predictor G_psi(tau^t, t) of eq. "objective for gap predictor".

As in the paper's appendix D and the official code: the diffusion model's time MLP and down path
are copied from its bundle and frozen (feature extractor; ``train_backbone``, a deviation,
fine-tunes the copy); a trainable mid part (two residual temporal blocks, each followed by a
down-sampling, channels halved each time, like Diffuser's ValueFunction) and an MLP head on
[features, time embedding] predict the restoration gap.
"""
from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass

import torch
from torch import nn

from rgg_ros.diffusion.traced_inference import TracedInference
from rgg_ros.diffusion.unet import TemporalUNet
from rgg_ros.diffusion.unet_blocks import Downsample1d, ResidualTemporalBlock


@dataclass(frozen=True)
class GapPredictorConfig:
    mid_divisors: tuple = (2, 4)   # channels of the two trainable mid blocks: mid_dim / d
    head_hidden_div: int = 2       # MLP hidden width: fc_dim / head_hidden_div
    train_backbone: bool = False   # a deviation: also fine-tune the copied time MLP and down path
                                   # (paper: frozen); the planner's own weights never change

    def __post_init__(self):
        object.__setattr__(self, "mid_divisors", tuple(int(d) for d in self.mid_divisors))

    @classmethod
    def from_dict(cls, d: dict) -> "GapPredictorConfig":
        return cls(**d)

    def to_dict(self) -> dict:
        return asdict(self)


class GapPredictor(TracedInference, nn.Module):
    """G_psi(tau^t, t) -> predicted restoration gap (B,), for normalized plans (B, K, C).

    ``forward`` is ``forward_eager``, through a trace when ``traced_inference`` is on; only an eager
    call records ``last_features`` (Grad-CAM runs it inside ``eager_inference``)."""

    def __init__(self, unet: TemporalUNet, cfg: GapPredictorConfig = GapPredictorConfig()):
        super().__init__()
        self.cfg = cfg
        self.horizon = unet.horizon
        self.transition_dim = unet.transition_dim
        # the feature extractor: a copy, so training never touches the planner's weights
        self.time_mlp = copy.deepcopy(unet.time_mlp).requires_grad_(cfg.train_backbone)
        self.downs = copy.deepcopy(unet.downs).requires_grad_(cfg.train_backbone)
        ucfg = unet.cfg
        mid_dim = ucfg.dim * ucfg.dim_mults[-1]
        c1, c2 = (mid_dim // d for d in cfg.mid_divisors)

        def block(c_in, c_out):
            return ResidualTemporalBlock(c_in, c_out, ucfg.dim, ucfg.kernel_size, math.gcd(ucfg.groups, c_out))

        self.mid_block1, self.mid_down1 = block(mid_dim, c1), Downsample1d(c1)
        self.mid_block2, self.mid_down2 = block(c1, c2), Downsample1d(c2)
        with torch.no_grad():
            length = self._mid(torch.zeros(1, self.horizon, self.transition_dim),
                               torch.zeros(1, dtype=torch.long))[0].shape[-1]
        fc_dim = c2 * length
        self.head = nn.Sequential(
            nn.Linear(fc_dim + ucfg.dim, fc_dim // cfg.head_hidden_div),
            nn.Mish(),
            nn.Linear(fc_dim // cfg.head_hidden_div, 1),
        )
        self.last_features: torch.Tensor | None = None  # mid activations of the last eager call (Grad-CAM)
        self.last_mid_output: torch.Tensor | None = None
        self.calibrated_threshold: float | None = None   # b recorded in its bundle, if any

    def encode(self, x: torch.Tensor, t: torch.Tensor):
        """The frozen down path of the diffusion model: (features (B, C, L), time embedding)."""
        t_emb = self.time_mlp(t)
        h = x.transpose(1, 2)
        for resnet, resnet2, downsample in self.downs:
            h = downsample(resnet2(resnet(h, t_emb), t_emb))
        return h, t_emb

    def _mid(self, x: torch.Tensor, t: torch.Tensor):
        h, t_emb = self.encode(x, t)
        features = self.mid_block2(self.mid_down1(self.mid_block1(h, t_emb)), t_emb)
        return self.mid_down2(features), features, t_emb

    def forward_eager(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        h, features, t_emb = self._mid(x, t)
        self.last_features = features  # Selvaraju's Grad-CAM layer: the last mid block, before its down-sampling
        self.last_mid_output = h       # the official code's Grad-CAM layer: the mid part's output
        return self.head(torch.cat([h.flatten(1), t_emb], dim=1)).squeeze(-1)

    def trainable_state_dict(self) -> dict:
        return {k: v for k, v in self.state_dict().items() if not k.startswith(("time_mlp.", "downs."))}
