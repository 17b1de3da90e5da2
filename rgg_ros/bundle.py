"""Model bundles: a folder with ``config.json`` and ``model.safetensors`` (never a pickle).

``config.json`` holds ``kind`` (what the weights are), ``model`` (the typed config that rebuilds
the network), ``weights`` (file name, dtype, sha256) and free-form ``training`` / ``metrics``
records. Loading rebuilds the network from the config and refuses weights that disagree with it,
naming the first mismatches, so a bundle is either usable or rejected with a reason.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

FORMAT = "rgg_ros.bundle/1"
CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
SHIPPED_DIR = Path(__file__).resolve().parent / "models"


class BundleError(ValueError):
    """A bundle is missing, malformed, or its config and weights disagree."""


def shipped_bundles() -> list[str]:
    return sorted(p.name for p in SHIPPED_DIR.iterdir() if (p / CONFIG_NAME).is_file()) if SHIPPED_DIR.is_dir() else []


def resolve_bundle(name_or_path: str | os.PathLike) -> Path:
    """A path to a bundle folder, or the name of a shipped bundle (``maze2d-large``)."""
    p = Path(name_or_path)
    if (p / CONFIG_NAME).is_file():
        return p
    shipped = SHIPPED_DIR / str(name_or_path)
    if (shipped / CONFIG_NAME).is_file():
        return shipped
    if p.exists():
        raise BundleError(f"{p}: not a bundle (no {CONFIG_NAME})")
    raise BundleError(f"bundle {str(name_or_path)!r} not found: not a folder with {CONFIG_NAME}, "
                      f"nor a shipped bundle ({', '.join(shipped_bundles()) or 'none shipped'})")


def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def bundle_hash(path: str | os.PathLike) -> str:
    """Identity of a bundle: the sha256 of its weights file (as recorded in its config)."""
    return read_config(resolve_bundle(path))["weights"]["sha256"]


def save_bundle(out_dir: str | os.PathLike, kind: str, model_config: dict, state_dict: dict,
                training: dict | None = None, metrics: dict | None = None,
                dtype: torch.dtype = torch.float32) -> Path:
    """Write a bundle atomically (a temporary folder renamed into place)."""
    out = Path(out_dir)
    tmp = out.with_name(out.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    tensors = {k: v.detach().to(dtype).contiguous().cpu() if v.is_floating_point() else v.contiguous().cpu()
               for k, v in state_dict.items()}
    save_file(tensors, str(tmp / WEIGHTS_NAME))
    config = {
        "format": FORMAT,
        "kind": kind,
        "model": model_config,
        "weights": {"file": WEIGHTS_NAME, "dtype": str(dtype).replace("torch.", ""),
                    "sha256": file_sha256(tmp / WEIGHTS_NAME)},
        "training": training or {},
        "metrics": metrics or {},
    }
    (tmp / CONFIG_NAME).write_text(json.dumps(config, indent=2) + "\n")
    if out.exists():
        shutil.rmtree(out)
    os.replace(tmp, out)
    return out


def read_config(path: Path) -> dict:
    cfg_path = Path(path) / CONFIG_NAME
    try:
        config = json.loads(cfg_path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise BundleError(f"{cfg_path}: unreadable bundle config ({e})") from None
    for key in ("format", "kind", "model", "weights"):
        if key not in config:
            raise BundleError(f"{cfg_path}: bundle config lacks {key!r}")
    if config["format"] != FORMAT:
        raise BundleError(f"{cfg_path}: format {config['format']!r}, expected {FORMAT!r}")
    return config


def load_weights_into(path: Path, module: torch.nn.Module, config: dict) -> None:
    """Load the bundle's weights into ``module``, refusing any disagreement with its config."""
    wpath = Path(path) / config["weights"]["file"]
    if not wpath.is_file():
        raise BundleError(f"{path}: weights file {wpath.name} is missing")
    if file_sha256(wpath) != config["weights"]["sha256"]:
        raise BundleError(f"{wpath}: sha256 differs from the one recorded in {CONFIG_NAME}: "
                          f"the weights were replaced or corrupted")
    try:
        weights = load_file(str(wpath))
    except Exception as e:  # safetensors raises its own error types for damaged files
        raise BundleError(f"{wpath}: unreadable safetensors file ({e})") from None
    expected = module.state_dict()
    missing = sorted(set(expected) - set(weights))
    unexpected = sorted(set(weights) - set(expected))
    wrong = [f"{k}: weights {tuple(weights[k].shape)} vs config {tuple(expected[k].shape)}"
             for k in expected if k in weights and weights[k].shape != expected[k].shape]
    if missing or unexpected or wrong:
        parts = []
        if wrong:
            parts.append("shape mismatch " + "; ".join(wrong[:3]))
        if missing:
            parts.append(f"missing {missing[:3]}")
        if unexpected:
            parts.append(f"unexpected {unexpected[:3]}")
        raise BundleError(f"{path}: config and weights disagree: " + ", ".join(parts))
    module.load_state_dict({k: v.to(expected[k].dtype) for k, v in weights.items()})
