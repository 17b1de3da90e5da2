"""A behaviour policy as plain weights: a tanh-Gaussian MLP actor evaluated with numpy.

A policy folder holds ``policy.json`` (the config below, the weights' sha256 and the config's own
hash) and ``actor.safetensors`` (tensors only: nothing is unpickled). The network is the SAC actor
layout: hidden layers ``hidden.{i}.weight/bias`` with ReLU, a mean head ``mu`` and a log-std head
``log_std``; the action is ``tanh(mu)`` (deterministic) or ``tanh(mu + std * eps)`` (sampled), then
mapped from [-1, 1] onto the env's action bounds.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

POLICY_FORMAT = "sim_bridge.mlp_policy/1"
CONFIG_FILE = "policy.json"
WEIGHTS_FILE = "actor.safetensors"
# SAC's clamp on the log-std head (stable-baselines3 and rlkit both use these bounds)
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0


class PolicyError(ValueError):
    """A policy folder is missing, damaged, edited or does not match its config."""


@dataclass(frozen=True)
class MlpPolicyConfig:
    env: str
    observation_dim: int
    action_dim: int
    hidden_sizes: tuple[int, ...]
    action_low: tuple[float, ...]
    action_high: tuple[float, ...]
    # where the weights came from (algorithm, training step, evaluation return, ...); free-form
    source: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ("observation_dim", "action_dim"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise PolicyError(f"policy config {name!r} must be an integer >= 1, got {v!r}")
        if not self.hidden_sizes or not all(isinstance(h, int) and not isinstance(h, bool) and h >= 1
                                            for h in self.hidden_sizes):
            raise PolicyError(f"policy config 'hidden_sizes' must be integers >= 1, got {self.hidden_sizes!r}")
        for name in ("action_low", "action_high"):
            v = getattr(self, name)
            if len(v) != self.action_dim or not all(isinstance(x, (int, float)) and math.isfinite(x) for x in v):
                raise PolicyError(f"policy config {name!r} must be {self.action_dim} finite numbers, got {v!r}")
        if not all(lo < hi for lo, hi in zip(self.action_low, self.action_high)):
            raise PolicyError(f"policy config: action_low must lie below action_high, got "
                              f"{self.action_low} / {self.action_high}")

    def tensor_shapes(self) -> dict[str, tuple[int, ...]]:
        shapes, width = {}, self.observation_dim
        for i, h in enumerate(self.hidden_sizes):
            shapes[f"hidden.{i}.weight"], shapes[f"hidden.{i}.bias"] = (h, width), (h,)
            width = h
        for head in ("mu", "log_std"):
            shapes[f"{head}.weight"], shapes[f"{head}.bias"] = (self.action_dim, width), (self.action_dim,)
        return shapes

    @classmethod
    def from_json(cls, d: dict, where: str) -> "MlpPolicyConfig":
        names = {f.name for f in fields(cls)}
        unknown, missing = set(d) - names, {n for n in names if n != "source"} - set(d)
        if unknown or missing:
            raise PolicyError(f"{where}: config fields unknown {sorted(unknown)} / missing {sorted(missing)}")
        try:
            return cls(**{**d, "hidden_sizes": tuple(d["hidden_sizes"]), "action_low": tuple(d["action_low"]),
                          "action_high": tuple(d["action_high"])})
        except PolicyError as e:
            raise PolicyError(f"{where}: {e}") from None
        except TypeError as e:
            raise PolicyError(f"{where}: bad config ({e})") from None


def _canonical(obj) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def save_policy(folder: str | os.PathLike, config: MlpPolicyConfig, tensors: dict[str, np.ndarray]) -> Path:
    """Write the weights, then the config that names their hash (each atomically); returns the folder.

    A reader sees either the old pair or the new one: the config is replaced last and the loader
    refuses weights whose hash is not the config's.
    """
    from safetensors.numpy import save

    expected = config.tensor_shapes()
    if set(tensors) != set(expected):
        raise PolicyError(f"policy tensors {sorted(tensors)} do not match the config's {sorted(expected)}")
    arrays = {}
    for k, shape in expected.items():
        a = np.ascontiguousarray(tensors[k], dtype=np.float32)
        if a.shape != shape:
            raise PolicyError(f"policy tensor {k!r} has shape {a.shape}, the config needs {shape}")
        if not np.all(np.isfinite(a)):
            raise PolicyError(f"policy tensor {k!r} holds NaN or inf")
        arrays[k] = a
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    blob = save(arrays)
    _atomic_write(out / WEIGHTS_FILE, blob)
    body = {"format": POLICY_FORMAT, "config": asdict(config),
            "weights": {"file": WEIGHTS_FILE, "sha256": hashlib.sha256(blob).hexdigest()}}
    body["content_sha256"] = hashlib.sha256(_canonical(body)).hexdigest()
    _atomic_write(out / CONFIG_FILE, json.dumps(body, indent=2).encode())
    return out


def policy_hash(folder: str | os.PathLike) -> str:
    """The policy's identity: its config's content hash (which covers the weights' hash)."""
    return MlpPolicy.load(folder).content_sha256


class MlpPolicy:
    """A loaded, verified policy. ``act(obs)`` is deterministic; ``act(obs, rng)`` samples."""

    def __init__(self, config: MlpPolicyConfig, tensors: dict[str, np.ndarray], content_sha256: str = ""):
        self.config = config
        self.content_sha256 = content_sha256
        self._hidden = [(tensors[f"hidden.{i}.weight"].astype(np.float64), tensors[f"hidden.{i}.bias"].astype(np.float64))
                        for i in range(len(config.hidden_sizes))]
        self._mu = (tensors["mu.weight"].astype(np.float64), tensors["mu.bias"].astype(np.float64))
        self._log_std = (tensors["log_std.weight"].astype(np.float64), tensors["log_std.bias"].astype(np.float64))
        self._low = np.asarray(config.action_low, np.float64)
        self._high = np.asarray(config.action_high, np.float64)

    @classmethod
    def load(cls, folder: str | os.PathLike) -> "MlpPolicy":
        from safetensors import SafetensorError
        from safetensors.numpy import load

        folder = Path(folder)
        cfg_path = folder / CONFIG_FILE
        if not cfg_path.is_file():
            raise PolicyError(f"{folder}: no {CONFIG_FILE}: not a policy folder")
        try:
            body = json.loads(cfg_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise PolicyError(f"{cfg_path}: unreadable ({e})") from None
        if not isinstance(body, dict) or body.get("format") != POLICY_FORMAT:
            raise PolicyError(f"{cfg_path}: 'format' must be {POLICY_FORMAT!r}")
        claimed = body.get("content_sha256")
        unsigned = {k: v for k, v in body.items() if k != "content_sha256"}
        if claimed != hashlib.sha256(_canonical(unsigned)).hexdigest():
            raise PolicyError(f"{cfg_path}: content does not match 'content_sha256' (edited or damaged)")
        config = MlpPolicyConfig.from_json(body.get("config", {}), str(cfg_path))
        weights = body.get("weights", {})
        if weights.get("file") != WEIGHTS_FILE:
            raise PolicyError(f"{cfg_path}: 'weights.file' must be {WEIGHTS_FILE!r}")
        try:
            blob = (folder / WEIGHTS_FILE).read_bytes()
        except OSError as e:
            raise PolicyError(f"{folder / WEIGHTS_FILE}: unreadable ({e})") from None
        if hashlib.sha256(blob).hexdigest() != weights.get("sha256"):
            raise PolicyError(f"{folder / WEIGHTS_FILE}: sha256 differs from the config's 'weights.sha256'")
        try:
            tensors = load(blob)
        except (SafetensorError, ValueError) as e:
            raise PolicyError(f"{folder / WEIGHTS_FILE}: not a safetensors file ({e})") from None
        for k, shape in config.tensor_shapes().items():
            if k not in tensors or tensors[k].shape != shape:
                got = tensors[k].shape if k in tensors else "missing"
                raise PolicyError(f"{folder / WEIGHTS_FILE}: tensor {k!r} is {got}, the config needs {shape}")
        return cls(config, tensors, claimed)

    def _heads(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h = np.asarray(obs, dtype=np.float64)
        if h.shape[-1] != self.config.observation_dim:
            raise ValueError(f"observation must have {self.config.observation_dim} entries, got shape {h.shape}")
        for w, b in self._hidden:
            h = np.maximum(h @ w.T + b, 0.0)
        mu = h @ self._mu[0].T + self._mu[1]
        log_std = np.clip(h @ self._log_std[0].T + self._log_std[1], LOG_STD_MIN, LOG_STD_MAX)
        return mu, log_std

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        """The action for ``obs`` (one or a batch): the mean without ``rng``, a sample with it."""
        mu, log_std = self._heads(obs)
        pre = mu if rng is None else mu + np.exp(log_std) * rng.standard_normal(mu.shape)
        squashed = np.tanh(pre)
        return self._low + (squashed + 1.0) * 0.5 * (self._high - self._low)


def copy_policy(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """Copy a verified policy folder's two files (weights first, config last, each atomically)."""
    src, dst = Path(src), Path(dst)
    MlpPolicy.load(src)  # never copy a damaged policy over a good one
    dst.mkdir(parents=True, exist_ok=True)
    _atomic_write(dst / WEIGHTS_FILE, (src / WEIGHTS_FILE).read_bytes())
    _atomic_write(dst / CONFIG_FILE, (src / CONFIG_FILE).read_bytes())
    return dst


def write_json_atomic(path: str | os.PathLike, obj) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic_write(path, json.dumps(obj, indent=2, allow_nan=False).encode())
    return path
