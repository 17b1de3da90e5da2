"""Save and load offline datasets: an ``.npz`` with D4RL's key names plus a JSON sidecar.

The sidecar records the generation parameters, the array shapes and a content hash (sha256 over
every array's name, dtype, shape and bytes), so loading can tell a truncated or edited file from a
good one and say which problem it found.
"""
from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1
# key -> (dtype, trailing shape); every array has N rows.
SCHEMA: dict[str, tuple[str, tuple[int, ...]]] = {
    "observations": ("float32", (4,)),
    "actions": ("float32", (2,)),
    "rewards": ("float32", ()),
    "terminals": ("bool", ()),
    "timeouts": ("bool", ()),
    "infos/goal": ("float32", (2,)),
}


class DatasetError(ValueError):
    """A dataset file is missing, truncated, edited or of the wrong layout."""


def content_hash(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(f"{key}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _atomic_write_bytes(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def save_dataset(out_dir: str | os.PathLike, name: str, arrays: dict[str, np.ndarray],
                 params: dict) -> Path:
    """Write ``<out_dir>/<name>.npz`` and ``<name>.json`` atomically; returns the npz path."""
    _check_schema(arrays, where=f"dataset {name!r} being saved")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    npz = out / f"{name}.npz"
    _atomic_write_bytes(npz, lambda f: np.savez(f, **arrays))
    meta = {
        "format_version": FORMAT_VERSION,
        "name": name,
        "content_sha256": content_hash(arrays),
        "shapes": {k: list(v.shape) for k, v in arrays.items()},
        "params": params,
    }
    _atomic_write_bytes(out / f"{name}.json", lambda f: f.write(json.dumps(meta, indent=2).encode()))
    return npz


def load_dataset(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict]:
    """Load and verify a dataset; ``path`` is the ``.npz`` (its ``.json`` must sit beside it)."""
    npz = Path(path)
    sidecar = npz.with_suffix(".json")
    if not npz.is_file():
        raise DatasetError(f"{npz}: dataset file not found")
    if not sidecar.is_file():
        raise DatasetError(f"{npz}: sidecar {sidecar.name} with the content hash is missing")
    try:
        meta = json.loads(sidecar.read_text())
        expected_hash = meta["content_sha256"]
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise DatasetError(f"{sidecar}: unreadable sidecar ({e})") from None
    try:
        with np.load(npz, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as e:
        raise DatasetError(f"{npz}: truncated or not a valid .npz file ({type(e).__name__}: {e})") from None
    _check_schema(arrays, where=str(npz))
    for key, shape in meta.get("shapes", {}).items():
        if key in arrays and list(arrays[key].shape) != shape:
            raise DatasetError(f"{npz}: array {key!r} has shape {list(arrays[key].shape)}, "
                               f"the sidecar says {shape} (truncated?)")
    actual = content_hash(arrays)
    if actual != expected_hash:
        raise DatasetError(f"{npz}: content hash {actual[:12]} does not match the sidecar's "
                           f"{expected_hash[:12]}: the file was edited or corrupted")
    return arrays, meta


def _check_schema(arrays: dict[str, np.ndarray], where: str) -> None:
    missing = [k for k in SCHEMA if k not in arrays]
    if missing:
        raise DatasetError(f"{where}: missing arrays {missing}")
    n = len(arrays["observations"])
    for key, (dtype, trailing) in SCHEMA.items():
        a = arrays[key]
        if a.dtype != np.dtype(dtype):
            raise DatasetError(f"{where}: array {key!r} has dtype {a.dtype}, expected {dtype}")
        if a.shape != (n, *trailing):
            raise DatasetError(f"{where}: array {key!r} has shape {a.shape}, expected {(n, *trailing)}")
    if not np.all(np.isfinite(arrays["observations"])):
        raise DatasetError(f"{where}: observations contain NaN or inf")
