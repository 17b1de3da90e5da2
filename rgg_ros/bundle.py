"""Model bundles: a folder with ``config.json`` and ``model.safetensors`` (never a pickle).

``config.json`` holds ``kind`` (what the weights are), ``model`` (the typed config that rebuilds
the network), ``weights`` (file name, dtype, sha256), free-form ``training`` / ``metrics`` records
and ``content_sha256``: the sha256 of the whole config (the weights' sha256 included), which is the
bundle's identity. Loading refuses a config whose hash does not match its content, any field out of
range (named by file and field), weights outside the bundle folder, weights that differ from their
recorded hash, and weights that disagree with the config, so a bundle is either usable as it was
written or rejected with a reason.

``RGG_BUNDLE_ROOTS`` (folders separated by ``os.pathsep``), when set, confines every load to
bundles inside those folders; ``resolve_bundle(..., allowed_roots=...)`` confines one load further.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from rgg_ros.atomic_folder import replace_folder
from rgg_ros.bundle_schema import DIFFUSER_KIND, FieldError, check_bundle_config

FORMAT = "rgg_ros.bundle/2"
UNSIGNED_FORMATS = ("rgg_ros.bundle/1",)  # written before configs were hashed
CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
HASH_FIELD = "content_sha256"
ROOTS_ENV = "RGG_BUNDLE_ROOTS"
SHIPPED_DIR = Path(__file__).resolve().parent / "models"


class BundleError(ValueError):
    """A bundle is missing, malformed, outside the allowed folders, or its config and weights disagree."""


def shipped_bundles() -> list[str]:
    return sorted(p.name for p in SHIPPED_DIR.iterdir() if (p / CONFIG_NAME).is_file()) if SHIPPED_DIR.is_dir() else []


# ---------------------------------------------------------------------- where bundles may come from
def _is_inside(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def bundle_roots_from_env() -> list[Path] | None:
    """The folders ``RGG_BUNDLE_ROOTS`` allows, or None when it is unset or empty (no limit);
    BundleError for an empty entry (``":"``, ``"a::b"``), which would otherwise read as no limit."""
    value = os.environ.get(ROOTS_ENV, "")
    if not value.strip():
        return None
    entries = value.split(os.pathsep)
    if any(not e.strip() for e in entries):
        raise BundleError(f"${ROOTS_ENV}={value!r} has an empty entry: name every folder bundles may be "
                          f"loaded from, separated by {os.pathsep!r} (unset it for no limit)")
    return [Path(e) for e in entries]


def _outside(path: Path, allowed_roots=None) -> str | None:
    """Which limit ``path``'s real location (symlinks followed) lies outside, as the message names
    it: the ``RGG_BUNDLE_ROOTS`` folders when set, ``allowed_roots`` when given; None inside all."""
    real = Path(os.path.realpath(path))
    limits = [(f"${ROOTS_ENV}", bundle_roots_from_env())]
    if allowed_roots is not None:
        roots = [allowed_roots] if isinstance(allowed_roots, (str, os.PathLike)) else list(allowed_roots)
        limits.append(("allowed_roots", [Path(r) for r in roots]))
    for name, roots in limits:
        if roots is None:
            continue
        real_roots = [Path(os.path.realpath(r)) for r in roots]
        if not any(_is_inside(real, r) for r in real_roots):
            return f"{name}: {', '.join(map(str, real_roots)) or 'none'}"
    return None


def check_bundle_location(path: Path, allowed_roots=None) -> None:
    """Refuse ``path`` unless its real location is inside every given limit (``_outside``)."""
    limit = _outside(path, allowed_roots)
    if limit is not None:
        raise BundleError(f"{path}: bundle is outside the folders bundles may be loaded from ({limit})")


def resolve_bundle(name_or_path: str | os.PathLike, allowed_roots=None) -> Path:
    """A path to a bundle folder, or the name of a shipped bundle (``maze2d-large``), inside the
    allowed folders (``allowed_roots`` and ``$RGG_BUNDLE_ROOTS``; unrestricted when neither is set).
    Outside them, a path that exists and one that does not get the same answer: whether a file
    exists there is not for a caller of this planner to learn."""
    p = Path(name_or_path)
    if not (p / CONFIG_NAME).is_file() and (SHIPPED_DIR / str(name_or_path) / CONFIG_NAME).is_file():
        p = SHIPPED_DIR / str(name_or_path)
    check_bundle_location(p, allowed_roots)   # before anything about what lies there is said
    if not (p / CONFIG_NAME).is_file():
        if p.exists():
            raise BundleError(f"{p}: not a bundle (no {CONFIG_NAME})")
        raise BundleError(f"bundle {str(name_or_path)!r} not found: not a folder with {CONFIG_NAME}, "
                          f"nor a shipped bundle ({', '.join(shipped_bundles()) or 'none shipped'})")
    return p


def _file_in_bundle(folder: Path, name: str, what: str) -> Path:
    """``folder / name``, refused unless it really lies in the folder (no ``..``, no symlink out)."""
    path = Path(folder) / name
    if not _is_inside(Path(os.path.realpath(path)), Path(os.path.realpath(folder))) or Path(name).name != name:
        raise BundleError(f"{path}: {what} lies outside its bundle folder {folder}")
    return path


# ---------------------------------------------------------------------- hashes
def file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def config_content_hash(config: dict) -> str:
    """sha256 of the config without its own hash field, in canonical JSON (sorted keys, no spaces)."""
    body = {k: v for k, v in config.items() if k != HASH_FIELD}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def bundle_hash(path: str | os.PathLike, allowed_roots=None) -> str:
    """Identity of a bundle: the content hash of its config, which covers the weights' sha256."""
    return read_config(resolve_bundle(path, allowed_roots))[HASH_FIELD]


# ---------------------------------------------------------------------- reading
def _parse_config(cfg_path: Path) -> dict:
    try:
        config = json.loads(cfg_path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
        raise BundleError(f"{cfg_path}: unreadable bundle config ({e})") from None
    if isinstance(config, dict) and config.get("format") in UNSIGNED_FORMATS:
        raise BundleError(f"{cfg_path}: format {config['format']!r} predates content hashes; check the bundle "
                          f"and re-sign it (rgg_ros.bundle.sign_bundle) to load it")
    return config


def _check_fields(config: dict, cfg_path: Path, signed: bool = True) -> None:
    try:
        check_bundle_config(config, FORMAT, HASH_FIELD, signed)
    except FieldError as e:
        raise BundleError(f"{cfg_path}: {e}") from None


def read_config(path: Path) -> dict:
    """The validated config of the bundle folder ``path``: every field in range, hash matching."""
    cfg_path = _file_in_bundle(Path(path), CONFIG_NAME, CONFIG_NAME)
    config = _parse_config(cfg_path)
    _check_fields(config, cfg_path)
    actual = config_content_hash(config)
    if actual != config[HASH_FIELD]:
        raise BundleError(f"{cfg_path}: content hash {actual[:12]} differs from the recorded {HASH_FIELD} "
                          f"{config[HASH_FIELD][:12]}: the config was edited or corrupted")
    return config


def read_diffuser_config(name_or_path, allowed_roots=None) -> tuple[Path, dict]:
    """(folder, validated config) of a Diffuser bundle; BundleError naming the bundle's kind where it
    is another network (a gap predictor, value function, ...) that belongs beside a Diffuser."""
    path = resolve_bundle(name_or_path, allowed_roots)
    config = read_config(path)
    if config["kind"] != DIFFUSER_KIND:
        raise BundleError(f"{path}: a {config['kind'].replace('_', '-')} bundle, not a Diffuser; give the "
                          f"Diffuser bundle it belongs to (for example {path.name.rsplit('-', 1)[0]!r})")
    return path, config


def diffuser_env(name_or_path, allowed_roots=None) -> str:
    """The task a Diffuser bundle was trained for (``read_diffuser_config``'s refusals)."""
    return read_diffuser_config(name_or_path, allowed_roots)[1]["model"]["env"]


def weights_path(path: Path, config: dict) -> Path:
    return _file_in_bundle(Path(path), config["weights"]["file"], "weights.file")


def load_weights_into(path: Path, module: torch.nn.Module, config: dict) -> None:
    """Load the bundle's weights into ``module``, refusing any disagreement with its config."""
    wpath = weights_path(path, config)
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


# ---------------------------------------------------------------------- writing
def _json_record(value):
    """A training / metrics record with NaN and inf replaced by None (JSON has no NaN; a loss
    that was never measured is ``null``)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_record(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_record(v) for v in value]
    return value


def _write_synced(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _signed(config: dict) -> dict:
    return {k: v for k, v in config.items() if k != HASH_FIELD} | {HASH_FIELD: config_content_hash(config)}


def _check_destination(out: Path) -> None:
    # the folder is replaced whole: never replace something that is not a bundle
    if os.path.lexists(out) and not (out.is_dir() and not out.is_symlink()
                                     and ((out / CONFIG_NAME).is_file() or not any(out.iterdir()))):
        raise BundleError(f"{out}: exists and is not a bundle folder; not replacing it")


def save_bundle(out_dir: str | os.PathLike, kind: str, model_config: dict, state_dict: dict,
                training: dict | None = None, metrics: dict | None = None,
                dtype: torch.dtype = torch.float32) -> Path:
    """Write a bundle into a temporary sibling folder, then swap it in place of ``out_dir``
    (the previous bundle stays whole until the new one is complete)."""
    out = Path(out_dir)
    _check_destination(out)
    tensors = {k: v.detach().to(dtype).contiguous().cpu() if v.is_floating_point() else v.contiguous().cpu()
               for k, v in state_dict.items()}
    for name, t in tensors.items():
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise BundleError(f"{out}: weight tensor {name} holds NaN or inf; not writing the bundle")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        save_file(tensors, str(tmp / WEIGHTS_NAME))
        with open(tmp / WEIGHTS_NAME, "rb") as f:
            os.fsync(f.fileno())
        config = {
            "format": FORMAT,
            "kind": kind,
            "model": json.loads(json.dumps(model_config)),  # tuples as lists, as a reader sees them
            "weights": {"file": WEIGHTS_NAME, "dtype": str(dtype).replace("torch.", ""),
                        "sha256": file_sha256(tmp / WEIGHTS_NAME)},
            "training": _json_record(training or {}),
            "metrics": _json_record(metrics or {}),
        }
        _check_fields(config, out / CONFIG_NAME, signed=False)
        config = _signed(config)
        _write_synced(tmp / CONFIG_NAME, (json.dumps(config, indent=2, allow_nan=False) + "\n").encode())
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; a bundle is as readable as any folder
        replace_folder(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def sign_bundle(path: str | os.PathLike) -> str:
    """Record the content hash of a bundle whose config was written before hashing (or edited on
    purpose and checked): validates every field and the weights' sha256 first. Returns the hash."""
    path = Path(path)
    cfg_path = _file_in_bundle(path, CONFIG_NAME, CONFIG_NAME)
    try:
        config = json.loads(cfg_path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise BundleError(f"{cfg_path}: unreadable bundle config ({e})") from None
    if not isinstance(config, dict):
        raise BundleError(f"{cfg_path}: not a JSON object")
    config = config | {"format": FORMAT}
    config.pop(HASH_FIELD, None)
    _check_fields(config, cfg_path, signed=False)
    config = _signed(config)
    wpath = weights_path(path, config)
    if not wpath.is_file() or file_sha256(wpath) != config["weights"]["sha256"]:
        raise BundleError(f"{wpath}: missing or its sha256 differs from weights.sha256; not signing")
    tmp = cfg_path.with_name(cfg_path.name + ".tmp")
    _write_synced(tmp, (json.dumps(config, indent=2, allow_nan=False) + "\n").encode())
    os.replace(tmp, cfg_path)
    return config[HASH_FIELD]
