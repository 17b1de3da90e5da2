"""The value function J_phi(tau^t, t) of value-guided sampling (Diffuser's ValueFunction).

Its shape is Diffuser's: a time MLP and the temporal U-Net's down path (its own weights, trained
from scratch), two residual temporal blocks that halve the channels, each followed by a
down-sampling, and an MLP head on [features, time embedding] to one number. That is the gap
predictor's network with a trainable backbone, so the same class serves both (and RGG+'s
attribution maps read it alike).

It is trained by MSE on noisy plans tau^t ~ q(tau^t | tau^0) at uniform t, the start re-inpainted,
against the discounted return of tau^0's first state. The head predicts the return standardized
by the training targets' mean and standard deviation (saved in the config), and J is returned in
return units, so a guide scale means what it means with Diffuser's value function.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch

from rgg_ros.diffusion.unet import TemporalUNet, UNetConfig
from rgg_ros.guidance.gap_predictor import GapPredictor, GapPredictorConfig


@dataclass(frozen=True)
class ValueConfig:
    mid_divisors: tuple = (2, 4)       # Diffuser's mid_dim // 2, mid_dim // 4
    head_hidden_div: int = 2           # Diffuser's fc_dim // 2
    discount: float = 0.997            # of the return it predicts
    termination_penalty: float = -100.0
    target_mean: float = 0.0           # of the training targets: J = mean + std * head
    target_std: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "mid_divisors", tuple(int(d) for d in self.mid_divisors))
        if not self.target_std > 0:
            raise ValueError(f"target_std must be > 0, got {self.target_std!r}")
        if not 0 < self.discount <= 1:
            raise ValueError(f"discount must be in (0, 1], got {self.discount!r}")

    @classmethod
    def from_dict(cls, d: dict) -> "ValueConfig":
        return cls(**d)

    def to_dict(self) -> dict:
        return asdict(self)


class ValueFunction(GapPredictor):
    """J_phi(tau^t, t) -> predicted return (B,), for normalized plans (B, K, A + O)."""

    def __init__(self, transition_dim: int, horizon: int, unet_cfg: UNetConfig, cfg: ValueConfig = ValueConfig()):
        # a fresh U-Net gives the down path its own (trainable) weights; only that part is kept
        backbone = TemporalUNet(transition_dim, horizon, unet_cfg)
        super().__init__(backbone, GapPredictorConfig(mid_divisors=cfg.mid_divisors,
                                                      head_hidden_div=cfg.head_hidden_div, train_backbone=True))
        self.value_cfg = cfg
        self.unet_cfg = unet_cfg

    def standardized(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """The head's output: the return in units of the training targets' spread."""
        return super().forward_eager(x, t)

    def forward_eager(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        c = self.value_cfg
        return c.target_mean + c.target_std * self.standardized(x, t)
