"""Value-function bundles: J_phi's weights, config and the plan space it reads.

J is trained apart from the diffusion model (as Diffuser's), on the same data, and reads plans in
the diffusion model's normalized units, horizon and noise schedule. So it is bound to that plan
space (env, horizon, layout, normalizer, T: ``plan_space_hash``), not to one set of diffusion
weights: a value function serves every diffusion bundle of the same plan space (and can be
trained while the diffusion model still trains), and is refused beside any other. Shipped
naming: the value function of ``hopper-medium`` is ``hopper-medium-value``.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from rgg_ros.bundle import CONFIG_NAME, HASH_FIELD, BundleError, load_weights_into, read_config, resolve_bundle, save_bundle
from rgg_ros.bundle_schema import VALUE_KIND
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.guidance.value_function import ValueConfig, ValueFunction

VALUE_SUFFIX = "-value"


def default_value_bundle(diffusion_bundle_name: str) -> str:
    return f"{diffusion_bundle_name}{VALUE_SUFFIX}"


def plan_space_hash(model_config) -> str:
    """sha256 of what J's input means: env, plan shape and layout, normalizer, diffusion steps T."""
    c = model_config
    body = {"env": c.env, "knots": c.knots, "stride": c.stride, "observation_dim": c.observation_dim,
            "action_dim": c.action_dim, "normalizer": c.normalizer, "n_timesteps": c.diffusion.n_timesteps}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def check_plan_space(path, model: dict, base, what: str, train_hint: str) -> None:
    """Refuse a bundle of ``what`` whose recorded plan space is not that of ``base``'s model."""
    if model.get("plan_space_sha256") != plan_space_hash(base.config):
        raise BundleError(f"{path}: this {what} reads plans of another plan space (env, horizon, layout, "
                          f"normalizer or T differ from diffusion bundle {base.bundle_id[:12]}); train one for "
                          f"this model ({train_hint})")


def save_value_bundle(out_dir, value: ValueFunction, plan_space_sha256: str, training: dict,
                      metrics: dict | None = None) -> Path:
    model = {"value_function": value.value_cfg.to_dict(), "unet": {**value.unet_cfg.__dict__,
                                                                   "dim_mults": list(value.unet_cfg.dim_mults)},
             "transition_dim": value.transition_dim, "horizon": value.horizon,
             "plan_space_sha256": plan_space_sha256}
    return save_bundle(out_dir, VALUE_KIND, model, value.state_dict(), training=training, metrics=metrics)


def load_value_function(name_or_path, base, allowed_roots=None) -> tuple[ValueFunction, str]:
    """J_phi for ``base``'s diffusion model (a LoadedDiffusion): (net, its bundle's identity hash)."""
    path = resolve_bundle(name_or_path, allowed_roots)
    raw = read_config(path)
    if raw["kind"] != VALUE_KIND:
        raise BundleError(f"{path}: a {raw['kind']!r} bundle, not a {VALUE_KIND}")
    m = raw["model"]
    check_plan_space(path, m, base, "value function", "rgg train value --bundle ...")
    if (m["transition_dim"], m["horizon"]) != (base.config.transition_dim, base.config.knots):
        raise BundleError(f"{path / CONFIG_NAME}: plans of {m['horizon']} x {m['transition_dim']}, the diffusion "
                          f"model's are {base.config.knots} x {base.config.transition_dim}")
    try:
        value = ValueFunction(m["transition_dim"], m["horizon"], UNetConfig.from_dict(m["unet"]),
                              ValueConfig.from_dict(m["value_function"]))
    except (ValueError, RuntimeError, ZeroDivisionError) as e:
        raise BundleError(f"{path / CONFIG_NAME}: model does not build ({e})") from None
    load_weights_into(path, value, raw)
    return value.eval().requires_grad_(False), raw[HASH_FIELD]
