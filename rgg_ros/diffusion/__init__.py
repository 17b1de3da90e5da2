"""Pure-torch diffusion core: Diffuser's temporal U-Net, noise schedule, sampler and normalizers."""
from rgg_ros.diffusion.conditioning import Conditions, apply_conditioning
from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig, GaussianDiffusion
from rgg_ros.diffusion.guided_step import Guide, guided_update
from rgg_ros.diffusion.normalizers import GaussianNormalizer, LimitsNormalizer, normalizer_from_dict
from rgg_ros.diffusion.samplers import ddim_step, ddim_timesteps, ddpm_step
from rgg_ros.diffusion.schedule import NoiseSchedule, cosine_beta_schedule
from rgg_ros.diffusion.unet import TemporalUNet, UNetConfig

__all__ = [
    "Conditions", "apply_conditioning",
    "DiffusionConfig", "GaussianDiffusion",
    "Guide", "guided_update",
    "GaussianNormalizer", "LimitsNormalizer", "normalizer_from_dict",
    "ddim_step", "ddim_timesteps", "ddpm_step",
    "NoiseSchedule", "cosine_beta_schedule",
    "TemporalUNet", "UNetConfig",
]
