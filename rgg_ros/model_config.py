"""The typed configuration of a trained planner model, saved as a bundle's ``config.json``."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
from rgg_ros.diffusion.unet import UNetConfig


@dataclass
class DiffuserConfig:
    """What a Diffuser bundle is: task, plan geometry, network, diffusion, normalizer."""

    env: str
    horizon: int                  # simulator steps a plan covers (Diffuser: 128 / 256 / 384)
    stride: int = 1               # the model plans every stride-th state (DEVIATION when > 1)
    observation_dim: int = 4
    action_dim: int = 0           # Maze2D plans positions/velocities only; the controller makes actions
    unet: UNetConfig = field(default_factory=UNetConfig)
    diffusion: DiffusionConfig = field(default_factory=DiffusionConfig)
    normalizer: dict = field(default_factory=dict)   # normalizer.to_dict(), fitted on the data

    def __post_init__(self):
        for name in ("horizon", "stride", "observation_dim"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if isinstance(self.action_dim, bool) or not isinstance(self.action_dim, int) or self.action_dim < 0:
            raise ValueError(f"action_dim must be an integer >= 0, got {self.action_dim!r}")
        if self.horizon % self.stride:
            raise ValueError(f"horizon {self.horizon} is not a multiple of stride {self.stride}")

    @property
    def knots(self) -> int:
        """States per plan: one every ``stride`` steps, the first at 0 and the last at horizon - stride."""
        return self.horizon // self.stride

    @property
    def transition_dim(self) -> int:
        return self.observation_dim + self.action_dim

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "DiffuserConfig":
        d = dict(d)
        d["unet"] = UNetConfig.from_dict(d.get("unet", {}))
        d["diffusion"] = DiffusionConfig.from_dict(d.get("diffusion", {}))
        return cls(**d)
