"""Copy a stable-baselines3 SAC actor's weights into a plain policy folder (safetensors + JSON).

The exported folder is what datasets are rolled out from and what is committed; SB3's own .zip
(which holds pickles) never leaves the run folder.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np


def actor_tensors(model) -> dict[str, np.ndarray]:
    """SB3's SAC actor: latent_pi = [Linear, ReLU] * n, then the mu and log_std heads."""
    actor = model.actor
    if getattr(actor, "use_sde", False):
        raise ValueError("exporting a gSDE actor is not supported (its noise is not a log-std head)")
    linears = [m for m in actor.latent_pi if hasattr(m, "weight")]
    out = {}
    for i, lin in enumerate(linears):
        out[f"hidden.{i}.weight"] = lin.weight.detach().cpu().numpy().copy()
        out[f"hidden.{i}.bias"] = lin.bias.detach().cpu().numpy().copy()
    for head in ("mu", "log_std"):
        lin = getattr(actor, head)
        out[f"{head}.weight"] = lin.weight.detach().cpu().numpy().copy()
        out[f"{head}.bias"] = lin.bias.detach().cpu().numpy().copy()
    return out


def export_actor(model, env_name: str, folder: str | Path, source: dict) -> Path:
    from sim_bridge.controllers.mlp_policy import MlpPolicyConfig, save_policy

    tensors = actor_tensors(model)
    n_hidden = sum(1 for k in tensors if k.startswith("hidden.") and k.endswith(".weight"))
    space = model.action_space
    config = MlpPolicyConfig(
        env=env_name,
        observation_dim=int(model.observation_space.shape[0]),
        action_dim=int(space.shape[0]),
        hidden_sizes=tuple(int(tensors[f"hidden.{i}.bias"].shape[0]) for i in range(n_hidden)),
        action_low=tuple(float(x) for x in space.low),
        action_high=tuple(float(x) for x in space.high),
        source=source,
    )
    return save_policy(folder, config, tensors)
