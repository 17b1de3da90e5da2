"""Gap-predictor bundles: weights plus the hash of the diffusion bundle they belong to.

A gap predictor is trained on one diffusion model's restoration gaps and carries a frozen copy of
that model's down path, so beside any other diffusion model it is meaningless: loading refuses it.
"""
from __future__ import annotations

from pathlib import Path

from rgg_ros.bundle import (CONFIG_NAME, HASH_FIELD, BundleError, load_weights_into, read_config,
                            resolve_bundle, save_bundle)
from rgg_ros.bundle_schema import DISCRIMINATOR_KIND, GAP_KIND  # noqa: F401 (re-exported names)
from rgg_ros.guidance.gap_predictor import GapPredictor, GapPredictorConfig


def save_gap_bundle(out_dir, predictor: GapPredictor, diffusion_bundle_sha256: str, training: dict,
                    metrics: dict | None = None, kind: str = GAP_KIND) -> Path:
    """``diffusion_bundle_sha256``: the identity (``bundle_hash``) of the diffusion bundle it belongs to."""
    model = {"gap_predictor": predictor.cfg.to_dict(), "diffusion_bundle_sha256": diffusion_bundle_sha256}
    return save_bundle(out_dir, kind, model, predictor.state_dict(), training=training, metrics=metrics)


def load_gap_predictor(name_or_path, planner, kind: str = GAP_KIND,
                       allowed_roots=None) -> tuple[GapPredictor, str]:
    """Load a gap predictor (or a discriminator) for ``planner``'s diffusion model: (net, its bundle's
    identity hash)."""
    path = resolve_bundle(name_or_path, allowed_roots)
    raw = read_config(path)
    if raw["kind"] != kind:
        raise BundleError(f"{path}: a {raw['kind']!r} bundle, not a {kind}")
    belongs_to = raw["model"].get("diffusion_bundle_sha256")
    if belongs_to != planner.bundle_id:
        raise BundleError(f"{path}: this gap predictor belongs to diffusion bundle {str(belongs_to)[:12]}, "
                          f"not to the loaded one ({planner.bundle_id[:12]}); train one for this model")
    try:
        predictor = GapPredictor(planner.diffusion.model, GapPredictorConfig.from_dict(raw["model"]["gap_predictor"]))
    except (ValueError, RuntimeError, ZeroDivisionError) as e:  # e.g. divisors wider than the model's channels
        raise BundleError(f"{path / CONFIG_NAME}: model.gap_predictor does not fit the diffusion model ({e})") from None
    load_weights_into(path, predictor, raw)
    predictor.calibrated_threshold = raw.get("metrics", {}).get("gap_threshold")
    return predictor.eval().requires_grad_(False), raw[HASH_FIELD]


def default_gap_bundle(diffusion_bundle_name: str) -> str:
    """Shipped naming: the gap predictor of ``maze2d-large`` is ``maze2d-large-gap``."""
    return f"{diffusion_bundle_name}-gap"


def default_discriminator_bundle(diffusion_bundle_name: str) -> str:
    return f"{diffusion_bundle_name}-dg"
