"""One-file training checkpoints: model, EMA, optimizer and RNG states in a safetensors file.

A single file can be replaced atomically (write a temporary file, then ``os.replace``), so a run
killed at any moment leaves either the previous checkpoint or the new one, never half of one.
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


def save_checkpoint(path: Path, tensors: dict[str, torch.Tensor], meta: dict) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tensors = {k: v.detach().contiguous().cpu() for k, v in tensors.items()}
    meta_json = json.dumps(meta)
    save_file(tensors, str(tmp), metadata={META_KEY: meta_json, HASH_KEY: content_hash(tensors, meta_json)})
    with open(tmp, "rb") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(path: Path) -> tuple[dict[str, torch.Tensor], dict]:
    """(tensors, meta) of a checkpoint whose content matches its recorded hash."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: checkpoint not found")
    try:
        with safe_open(str(path), framework="pt") as f:
            header = f.metadata() or {}
        tensors = load_file(str(path))
    except Exception as e:  # safetensors raises its own error types for damaged files
        raise CheckpointError(f"{path}: unreadable checkpoint ({type(e).__name__}: {e})") from None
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
