"""Save and load offline datasets: an ``.npz`` with D4RL's key names plus a JSON sidecar.

The sidecar records the generation parameters, the array shapes and a content hash (sha256 over
every array's name, dtype, shape and bytes), so loading can tell a truncated or edited file from a
good one and say which problem it found, naming the file and the array or sidecar key.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import re
import zipfile
import zlib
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
_SCHEMA_DEFAULT = SCHEMA

_SHA256 = re.compile(r"[0-9a-f]{64}")
_HEADER_READERS = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}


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
                 params: dict, schema: dict[str, tuple[str, tuple[int, ...]]] | None = None) -> Path:
    """Write ``<out_dir>/<name>.npz`` and ``<name>.json`` atomically; returns the npz path.
    ``schema`` defaults to Maze2D's; other domains pass their own (same form as ``SCHEMA``)."""
    _check_schema(arrays, where=f"dataset {name!r} being saved", schema=schema)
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


def load_dataset(path: str | os.PathLike,
                 schema: dict[str, tuple[str, tuple[int, ...]]] | None = None) -> tuple[dict[str, np.ndarray], dict]:
    """Load and verify a dataset; ``path`` is the ``.npz`` (its ``.json`` must sit beside it).

    The layout (every array's dtype and shape, against the schema, the sidecar and the bytes the
    file really holds) is checked from the npy headers before any array is read, so a header that
    claims a huge shape is refused instead of allocated; then every float array must be finite and
    the content hash must match the sidecar's.
    """
    npz = Path(path)
    sidecar = npz.with_suffix(".json")
    if not npz.is_file():
        raise DatasetError(f"{npz}: dataset file not found")
    if not sidecar.is_file():
        raise DatasetError(f"{npz}: sidecar {sidecar.name} with the content hash is missing")
    meta = read_sidecar(sidecar)
    layout = read_layout(npz)
    _check_layout(layout, where=str(npz), schema=schema)
    for key, shape in meta["shapes"].items():
        if key in layout and list(layout[key][0]) != shape:
            raise DatasetError(f"{npz}: array {key!r} has shape {list(layout[key][0])}, "
                               f"the sidecar says {shape} (truncated?)")
    try:
        with np.load(npz, allow_pickle=False) as f:
            arrays = {k: f[k] for k in f.files}
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as e:
        raise DatasetError(f"{npz}: truncated or not a valid .npz file ({type(e).__name__}: {e})") from None
    _check_finite(arrays, where=str(npz))
    actual = content_hash(arrays)
    if actual != meta["content_sha256"]:
        raise DatasetError(f"{npz}: content hash {actual[:12]} does not match the sidecar's "
                           f"{meta['content_sha256'][:12]}: the file was edited or corrupted")
    return arrays, meta


def read_sidecar(sidecar: Path) -> dict:
    """The sidecar's JSON, refused (naming the key) unless every field has the written type."""
    try:
        meta = json.loads(sidecar.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
        raise DatasetError(f"{sidecar}: unreadable sidecar ({e})") from None

    def bad(key: str, problem: str) -> DatasetError:
        return DatasetError(f"{sidecar}: sidecar {key!r} {problem}")

    if not isinstance(meta, dict):
        raise DatasetError(f"{sidecar}: sidecar must be a JSON object, got {type(meta).__name__}")
    for key in ("format_version", "content_sha256", "shapes", "params"):
        if key not in meta:
            raise bad(key, "is missing")
    if meta["format_version"] != FORMAT_VERSION or isinstance(meta["format_version"], bool):
        raise bad("format_version", f"is {meta['format_version']!r}, expected {FORMAT_VERSION}")
    if not isinstance(meta["content_sha256"], str) or not _SHA256.fullmatch(meta["content_sha256"]):
        raise bad("content_sha256", f"must be a sha256 (64 hex digits), got {meta['content_sha256']!r}")
    if not isinstance(meta["params"], dict):
        raise bad("params", f"must be an object, got {type(meta['params']).__name__}")
    shapes = meta["shapes"]
    if not isinstance(shapes, dict):
        raise bad("shapes", f"must be an object, got {type(shapes).__name__}")
    for key, shape in shapes.items():
        if not isinstance(shape, list) or not all(isinstance(d, int) and not isinstance(d, bool) and d >= 0
                                                  for d in shape):
            raise bad(f"shapes.{key}", f"must be a list of non-negative integers, got {shape!r}")
    if "name" in meta and not isinstance(meta["name"], str):
        raise bad("name", f"must be a string, got {meta['name']!r}")
    return meta


def read_layout(npz: Path) -> dict[str, tuple[tuple[int, ...], np.dtype]]:
    """Each member's (shape, dtype) from its npy header, checked against the bytes it holds,
    without reading any array."""
    layout = {}
    try:
        with zipfile.ZipFile(npz) as z:
            for info in z.infolist():
                if not info.filename.endswith(".npy"):
                    raise DatasetError(f"{npz}: member {info.filename!r} is not an .npy array")
                key = info.filename[: -len(".npy")]
                with z.open(info) as member:
                    version = np.lib.format.read_magic(member)
                    if version not in _HEADER_READERS:
                        raise DatasetError(f"{npz}: array {key!r} has npy format version {version}, "
                                           f"expected one of {sorted(_HEADER_READERS)}")
                    shape, _, dtype = _HEADER_READERS[version](member)
                    header_bytes = member.tell()
                if dtype.hasobject:
                    raise DatasetError(f"{npz}: array {key!r} holds Python objects (dtype {dtype}); "
                                       f"a dataset holds numbers only")
                claimed = math.prod(shape) * dtype.itemsize
                held = info.file_size - header_bytes
                if claimed != held:
                    raise DatasetError(f"{npz}: array {key!r} header claims shape {shape} ({claimed} bytes) "
                                       f"but the file holds {held} bytes (truncated or forged header)")
                layout[key] = (tuple(shape), dtype)
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as e:
        raise DatasetError(f"{npz}: truncated or not a valid .npz file ({type(e).__name__}: {e})") from None
    return layout


def _check_layout(layout: dict[str, tuple[tuple[int, ...], np.dtype]], where: str,
                  schema: dict[str, tuple[str, tuple[int, ...]]] | None = None) -> None:
    """Every schema array present with its dtype, all arrays with the same number of rows."""
    SCHEMA = _SCHEMA_DEFAULT if schema is None else schema  # noqa: N806 (the module constant's role)
    missing = [k for k in SCHEMA if k not in layout]
    if missing:
        raise DatasetError(f"{where}: missing arrays {missing}")
    n = layout["observations"][0][0] if layout["observations"][0] else 0
    for key, (shape, dtype) in layout.items():
        if key in SCHEMA:
            want_dtype, trailing = SCHEMA[key]
            if dtype != np.dtype(want_dtype):
                raise DatasetError(f"{where}: array {key!r} has dtype {dtype}, expected {want_dtype}")
            if shape != (n, *trailing):
                raise DatasetError(f"{where}: array {key!r} has shape {shape}, expected {(n, *trailing)}")
        elif not shape or shape[0] != n:
            raise DatasetError(f"{where}: array {key!r} has shape {shape}, expected {n} rows like observations")


def _check_finite(arrays: dict[str, np.ndarray], where: str) -> None:
    for key, a in arrays.items():
        if np.issubdtype(a.dtype, np.inexact) and not np.all(np.isfinite(a)):
            row = int(np.flatnonzero(~np.isfinite(a.reshape(len(a), -1)).all(axis=1))[0]) if a.ndim else 0
            raise DatasetError(f"{where}: array {key!r} holds NaN or inf (first at row {row})")


def _check_schema(arrays: dict[str, np.ndarray], where: str,
                  schema: dict[str, tuple[str, tuple[int, ...]]] | None = None) -> None:
    _check_layout({k: (np.shape(v), np.asarray(v).dtype) for k, v in arrays.items()}, where, schema)
    _check_finite(arrays, where)
