"""How far guidance pushes a plan in total, and the guide scale that keeps that push across samplers.

Each guided update moves the plan by alpha * Sigma_t * grad (``guided_update``), ``n_guide_steps``
times per denoising step, at every step t >= t_stopgrad. For a unit gradient the total push is
alpha * n_guide_steps * sum_t Sigma_t over the guided steps: a scale tuned for the reference
sampler (DDPM over every step of a long schedule) pushes far less under a few DDIM steps of a
short schedule. ``push_matched_alpha`` rescales it so both push alike.
"""
from __future__ import annotations

from typing import Sequence

from rgg_ros.diffusion.samplers import ddim_timesteps
from rgg_ros.diffusion.schedule import NoiseSchedule, cosine_beta_schedule


def guide_push(n_timesteps: int, timesteps: Sequence[int], t_stopgrad: int, n_guide_steps: int) -> float:
    """n_guide_steps * sum of Sigma_t over the guided ``timesteps`` (cosine schedule of T steps)."""
    variance = NoiseSchedule(cosine_beta_schedule(n_timesteps)).posterior_variance
    return float(n_guide_steps * sum(float(variance[t]) for t in timesteps if t >= t_stopgrad))


def sampler_timesteps(n_timesteps: int, ddim_steps: int | None) -> list[int]:
    """The steps a sampler visits: every step (DDPM, ``ddim_steps`` None) or DDIM's."""
    return list(range(n_timesteps - 1, -1, -1)) if ddim_steps is None else ddim_timesteps(n_timesteps, ddim_steps)


def push_matched_alpha(alpha: float, reference_timesteps: int, n_timesteps: int, ddim_steps: int | None,
                       t_stopgrad: int = 2, n_guide_steps: int = 2) -> float:
    """The guide scale whose total push under (T, ``ddim_steps``) equals ``alpha``'s under DDPM
    over the reference's ``reference_timesteps``."""
    reference = guide_push(reference_timesteps, sampler_timesteps(reference_timesteps, None), t_stopgrad, n_guide_steps)
    ours = guide_push(n_timesteps, sampler_timesteps(n_timesteps, ddim_steps), t_stopgrad, n_guide_steps)
    return alpha * reference / ours
