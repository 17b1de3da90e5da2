"""Per-dimension normalizers between world units and the diffusion model's units.

Both work over the last dimension of numpy arrays or torch tensors and are saved as plain lists
(`to_dict`), so a model bundle's config.json carries them without pickles.
"""
from __future__ import annotations

import numpy as np
import torch


def _as_like(param: np.ndarray, x):
    """The float64 parameter as the array type, dtype and device of x."""
    if isinstance(x, torch.Tensor):
        dtype = x.dtype if x.is_floating_point() else torch.float32
        return torch.as_tensor(param, dtype=dtype, device=x.device)
    return param


def _result_like(y, x):
    """Keep a floating numpy input's dtype (float32 stays float32)."""
    if isinstance(x, torch.Tensor):
        return y
    x = np.asarray(x)
    return y.astype(x.dtype if np.issubdtype(x.dtype, np.floating) else np.float32)


def _safe_scale(scale: np.ndarray) -> np.ndarray:
    # a constant dimension has no spread to divide by; leave it unscaled instead of dividing by 0
    return np.where(scale > 0, scale, 1.0)


class LimitsNormalizer:
    """Maps each dimension's [min, max] to [-1, 1] (Diffuser's Maze2D choice); constant dims to 0."""

    kind = "limits"

    def __init__(self, mins, maxs):
        self.mins = np.asarray(mins, dtype=np.float64)
        self.maxs = np.asarray(maxs, dtype=np.float64)
        if self.mins.shape != self.maxs.shape or self.mins.ndim != 1:
            raise ValueError(f"mins {self.mins.shape} and maxs {self.maxs.shape} must be equal 1-D shapes")
        if np.any(self.maxs < self.mins):
            raise ValueError("every max must be >= its min")
        self._center = (self.maxs + self.mins) / 2
        self._half_range = _safe_scale((self.maxs - self.mins) / 2)

    @classmethod
    def fit(cls, data: np.ndarray) -> "LimitsNormalizer":
        flat = np.asarray(data, dtype=np.float64).reshape(-1, np.shape(data)[-1])
        return cls(flat.min(axis=0), flat.max(axis=0))

    def normalize(self, x):
        y = (x - _as_like(self._center, x)) / _as_like(self._half_range, x)
        return _result_like(y, x)

    def unnormalize(self, x):
        # no clipping here (Diffuser clips): the sampler already clips, and round trips stay exact
        y = x * _as_like(self._half_range, x) + _as_like(self._center, x)
        return _result_like(y, x)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "mins": self.mins.tolist(), "maxs": self.maxs.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "LimitsNormalizer":
        return cls(d["mins"], d["maxs"])


class GaussianNormalizer:
    """Standardizes each dimension to zero mean, unit std (Diffuser's locomotion choice)."""

    kind = "gaussian"

    def __init__(self, mean, std):
        self.mean = np.asarray(mean, dtype=np.float64)
        self.std = np.asarray(std, dtype=np.float64)
        if self.mean.shape != self.std.shape or self.mean.ndim != 1:
            raise ValueError(f"mean {self.mean.shape} and std {self.std.shape} must be equal 1-D shapes")
        if np.any(self.std < 0):
            raise ValueError("std must be >= 0")
        self._scale = _safe_scale(self.std)

    @classmethod
    def fit(cls, data: np.ndarray) -> "GaussianNormalizer":
        flat = np.asarray(data, dtype=np.float64).reshape(-1, np.shape(data)[-1])
        return cls(flat.mean(axis=0), flat.std(axis=0))

    def normalize(self, x):
        y = (x - _as_like(self.mean, x)) / _as_like(self._scale, x)
        return _result_like(y, x)

    def unnormalize(self, x):
        y = x * _as_like(self._scale, x) + _as_like(self.mean, x)
        return _result_like(y, x)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "GaussianNormalizer":
        return cls(d["mean"], d["std"])


NORMALIZERS = {cls.kind: cls for cls in (LimitsNormalizer, GaussianNormalizer)}


def trailing_dims(normalizer, start: int):
    """The same normalizer over dimensions ``start:`` only: a transition normalizer (actions, then
    observations) read as the observations' one, for conditions that hold observations only."""
    if start == 0:
        return normalizer
    if isinstance(normalizer, LimitsNormalizer):
        return LimitsNormalizer(normalizer.mins[start:], normalizer.maxs[start:])
    return GaussianNormalizer(normalizer.mean[start:], normalizer.std[start:])


def normalizer_from_dict(d: dict):
    """Rebuild a normalizer from its `to_dict()` form; the "kind" key picks the class."""
    kind = d.get("kind")
    if kind not in NORMALIZERS:
        raise ValueError(f"unknown normalizer kind {kind!r}; expected one of {sorted(NORMALIZERS)}")
    return NORMALIZERS[kind].from_dict(d)
