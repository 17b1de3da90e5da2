"""Which planning methods exist, which a bundle supports, and the one factory that builds them.

Nodes, the demo and benchmarks build planners only through ``make_planner``, so RGG and RGG+
slot in by registering a builder here, without touching any caller. Pure python: no ROS here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

from rgg_ros.bundle import resolve_bundle
from rgg_ros.planner import Planner, SamplerConfig

METHODS = ("diffuser", "rgg", "rgg+")          # weakest to strongest: the best available is the last
ATTRIBUTIONS = ("gradcam", "saliency", "deeplift")

# Paper, Table "hyparam_maze" (Maze2D-Large bold values): alpha 0.05, beta 1.0, lambda 3.0.
DEFAULT_ALPHA = 0.05
DEFAULT_BETA = 1.0
DEFAULT_LAMBDA = 3.0
DEFAULT_ATTRIBUTION = "gradcam"   # the paper's map for Maze2D and block stacking
# Our threshold b on the predicted gap: halfway between the mean gap of clean (0.55) and artifact
# (1.59) Maze2D-Large plans measured in DESIGN.md; the paper leaves b to the user (Prop. 1).
DEFAULT_GAP_THRESHOLD = 1.0
# Samples per plan when n_samples is 0: Diffuser has no criterion to choose among samples, RGG
# keeps the one with the lowest predicted gap out of a batch of 8 (DESIGN.md, "RGG").
DEFAULT_SAMPLES = {"diffuser": 1, "rgg": 8, "rgg+": 8}
MAX_SAMPLES = 64                  # the largest candidate batch the references use (locomotion)


@dataclass(frozen=True)
class MethodParams:
    """Guidance and selection settings. ``lambda_`` is the paper's lambda (a Python keyword)."""

    alpha: float = DEFAULT_ALPHA
    beta: float = DEFAULT_BETA
    lambda_: float = DEFAULT_LAMBDA
    attribution: str = DEFAULT_ATTRIBUTION
    n_samples: int = 0            # 0: the method's default (DEFAULT_SAMPLES)
    gap_threshold: float = DEFAULT_GAP_THRESHOLD

    def __post_init__(self):
        for name in ("alpha", "beta", "lambda_"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name.rstrip('_')} must be a finite number >= 0, got {value!r}")
        if self.attribution not in ATTRIBUTIONS:
            raise ValueError(f"unknown attribution {self.attribution!r}; expected one of {ATTRIBUTIONS}")
        if not (isinstance(self.n_samples, int) and 0 <= self.n_samples <= MAX_SAMPLES):
            raise ValueError(f"n_samples must be an integer in [0, {MAX_SAMPLES}] (0: the method's "
                             f"default), got {self.n_samples!r}")
        g = self.gap_threshold
        if not (isinstance(g, (int, float)) and math.isfinite(g) and g > 0):
            raise ValueError(f"gap_threshold must be a finite number > 0, got {g!r}")

    def samples_for(self, method: str) -> int:
        return self.n_samples or DEFAULT_SAMPLES[method]


Builder = Callable[[str, SamplerConfig, MethodParams], Planner]


def _build_diffuser(bundle, sampler: SamplerConfig, params: MethodParams) -> Planner:
    # Diffuser has no guidance: alpha, beta, lambda and attribution do not apply to it.
    return Planner.from_bundle(bundle, sampler)


# method -> builder. RGG and RGG+ register theirs here once their planners exist.
BUILDERS: dict[str, Builder] = {"diffuser": _build_diffuser}


def available_methods(bundle) -> list[str]:
    """Methods this bundle can plan with, weakest first. Raises BundleError for a missing bundle."""
    resolve_bundle(bundle)
    return [m for m in METHODS if m in BUILDERS]


def best_method(bundle) -> str:
    return available_methods(bundle)[-1]


def make_planner(bundle, method: str = "diffuser", sampler: SamplerConfig | None = None,
                 **params) -> Planner:
    """A planner for ``bundle`` with ``method``; ``params`` are MethodParams fields (``lambda_``).

    Raises ValueError naming the available methods when ``method`` is not one of them.
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
    available = available_methods(bundle)
    if method not in available:
        raise ValueError(f"method {method!r} is not available for bundle {bundle!s}; "
                         f"available: {', '.join(available)}")
    return BUILDERS[method](bundle, sampler or SamplerConfig(), MethodParams(**params))
