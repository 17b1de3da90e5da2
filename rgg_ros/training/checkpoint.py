"""Training checkpoints: model, EMA, optimizer and RNG states in safetensors files.

The checkpoint file is replaced atomically (write a temporary file, then ``os.replace``), so a run
killed at any moment leaves either the previous checkpoint or the new one, never half of one.
``max_file_bytes`` splits a large checkpoint into parts no larger than that (so a run can be
committed to a repository that caps file sizes): the parts are written first, under names that
carry the step, and the main file, written last, names them; parts no main file names are removed
after it is in place. A run killed between the two finds the previous main file and its parts.
Non-tensor state (step, numpy RNG state, optimizer hyperparameters) rides in the file's metadata
as JSON, beside ``content_sha256``: the sha256 of every tensor (name, dtype, shape, bytes) and of
that JSON, checked on every load so a damaged checkpoint is refused instead of resumed from.
No pickle is involved at any point.
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import torch
from safetensors.torch import load_file, safe_open, save_file

META_KEY = "meta"
HASH_KEY = "content_sha256"


class CheckpointError(ValueError):
    """A checkpoint is unreadable, unhashed, or its content differs from its recorded hash."""


def content_hash(tensors: dict[str, torch.Tensor], meta_json: str) -> str:
    h = hashlib.sha256()
    for name in sorted(tensors):
        t = tensors[name].detach().cpu().contiguous()
        h.update(f"{name}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    h.update(meta_json.encode())
    return h.hexdigest()


PARTS_KEY = "parts"     # the main file's metadata: the part files it was written with


def _tensor_bytes(t: torch.Tensor) -> int:
    return t.numel() * t.element_size()


def split_into_parts(tensors: dict[str, torch.Tensor], max_bytes: int) -> list[dict[str, torch.Tensor]]:
    """Greedy groups of tensors (in name order) of at most ``max_bytes`` each; a tensor larger
    than that alone is refused, since no file could hold it under the cap."""
    groups: list[dict[str, torch.Tensor]] = [{}]
    size = 0
    for name in sorted(tensors):
        n = _tensor_bytes(tensors[name])
        if n > max_bytes:
            raise ValueError(f"tensor {name} is {n} bytes, over the {max_bytes}-byte file cap")
        if size + n > max_bytes and groups[-1]:
            groups.append({})
            size = 0
        groups[-1][name] = tensors[name]
        size += n
    return groups


def _write_atomically(path: Path, tensors: dict[str, torch.Tensor], metadata: dict[str, str]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    save_file(tensors, str(tmp), metadata=metadata)
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def part_name(path: Path, step_tag: str, index: int) -> str:
    return f"{path.stem}.{step_tag}.part{index}{path.suffix}"


def save_checkpoint(path: Path, tensors: dict[str, torch.Tensor], meta: dict,
                    max_file_bytes: int | None = None) -> None:
    """Write the checkpoint (split into parts of at most ``max_file_bytes`` where given)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tensors = {k: v.detach().contiguous().cpu() for k, v in tensors.items()}
    groups = [tensors] if max_file_bytes is None else split_into_parts(tensors, max_file_bytes)
    tag = f"step{int(meta.get('step', 0)):09d}"
    parts = [part_name(path, tag, i) for i in range(1, len(groups))]
    meta_json = json.dumps(meta)
    for name, group in zip(parts, groups[1:]):
        _write_atomically(path.parent / name, group, {})
    _write_atomically(path, groups[0], {META_KEY: meta_json, HASH_KEY: content_hash(tensors, meta_json),
                                        PARTS_KEY: json.dumps(parts)})
    for stale in path.parent.glob(f"{path.stem}.step*.part*{path.suffix}"):
        if stale.name not in parts:
            stale.unlink()


def load_checkpoint(path: Path) -> tuple[dict[str, torch.Tensor], dict]:
    """(tensors, meta) of a checkpoint whose content matches its recorded hash."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint not found")
    try:
        with safe_open(str(path), framework="pt") as f:
            header = f.metadata() or {}
        tensors = load_file(str(path))
        parts = json.loads(header.get(PARTS_KEY, "[]"))
    except Exception as e:  # safetensors raises its own error types for damaged files
        raise CheckpointError(f"{path}: unreadable checkpoint ({type(e).__name__}: {e})") from None
    for name in parts:
        part = path.parent / Path(str(name)).name   # a part lives beside its main file, nowhere else
        if not part.is_file():
            raise CheckpointError(f"{path}: checkpoint part {part.name} is missing; restore it or start the run afresh")
        try:
            tensors |= load_file(str(part))
        except Exception as e:
            raise CheckpointError(f"{part}: unreadable checkpoint part ({type(e).__name__}: {e})") from None
    if META_KEY not in header or HASH_KEY not in header:
        raise CheckpointError(f"{path}: checkpoint has no {'metadata' if META_KEY not in header else HASH_KEY} "
                              f"(damaged, or written before checkpoints were hashed); start the run afresh")
    actual = content_hash(tensors, header[META_KEY])
    if actual != header[HASH_KEY]:
        raise CheckpointError(f"{path}: content hash {actual[:12]} differs from the recorded {header[HASH_KEY][:12]}: "
                              f"the checkpoint is corrupted; restore a copy or start the run afresh")
    try:
        meta = json.loads(header[META_KEY])
    except json.JSONDecodeError as e:
        raise CheckpointError(f"{path}: unreadable checkpoint metadata ({e})") from None
    return tensors, meta


def optimizer_to_tensors(opt: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict]:
    """Flatten an optimizer state_dict into named tensors plus JSON-able groups."""
    sd = opt.state_dict()
    tensors, scalars = {}, {}
    for idx, state in sd["state"].items():
        for key, value in state.items():
            if torch.is_tensor(value):
                tensors[f"optim.{idx}.{key}"] = value
            else:
                scalars[f"{idx}.{key}"] = value
    return tensors, {"param_groups": sd["param_groups"], "scalars": scalars}


def optimizer_from_tensors(opt: torch.optim.Optimizer, tensors: dict[str, torch.Tensor], meta: dict) -> None:
    state: dict[int, dict] = {}
    for name, value in tensors.items():
        if name.startswith("optim."):
            _, idx, key = name.split(".", 2)
            state.setdefault(int(idx), {})[key] = value
    for name, value in meta["scalars"].items():
        idx, key = name.split(".", 1)
        state.setdefault(int(idx), {})[key] = value
    opt.load_state_dict({"state": state, "param_groups": meta["param_groups"]})
