"""Which planning methods exist, which a bundle supports, and the one factory that builds them.

Nodes, the demo, benchmarks and ``rgg eval`` build planners through ``make_planner``, so a method
is added here, without touching any caller. RGG and RGG+ need a gap
predictor bundle (``<bundle>-gap`` beside the diffusion bundle, or one named explicitly); without
one only Diffuser and the rankings that need no predictor (gap-rank, batch-gap) are available. The commands' baselines (DG, the realism / rarity /
knn rankings) are built here too but not offered by the nodes. Pure python: no ROS here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from rgg_ros.bundle import BundleError, resolve_bundle
from rgg_ros.planner import Planner, SamplerConfig

METHODS = ("diffuser", "rgg", "rgg+")          # weakest to strongest: the best available is the last
# Available for every bundle but never picked as "best": gap-rank keeps, of n_samples unguided
# candidates, the one with the lowest measured restoration gap (no predictor needed; ~0.1 s a
# candidate on one core). With a gap predictor beside the bundle its plans still carry G.
# batch-gap keeps the candidate closest to the others (the gap at t_hat = 1, read against the
# other candidates of the call): free, no predictor and no data either.
ON_REQUEST = ("gap-rank", "batch-gap")
ATTRIBUTIONS = ("gradcam", "saliency", "deeplift")

# Paper, Table "hyparam_maze" (Maze2D-Large bold values): alpha 0.05, beta 1.0, lambda 3.0.
DEFAULT_ALPHA = 0.05
DEFAULT_BETA = 1.0
DEFAULT_LAMBDA = 3.0
DEFAULT_ATTRIBUTION = "gradcam"   # the paper's map for Maze2D and block stacking
DEFAULT_T_STOPGRAD = 2            # Diffuser's value guidance (the official RGG code keeps it)
# The threshold b on the predicted gap (the paper leaves b to the user, Prop. 1). 0 means: the
# gap bundle's calibrated b (95th percentile of its predictions on held-out plans that cross no
# wall, recorded when it was trained), else FALLBACK_GAP_THRESHOLD.
DEFAULT_GAP_THRESHOLD = 0.0
FALLBACK_GAP_THRESHOLD = 1.0
# Samples per plan when n_samples is 0: Diffuser has no criterion to choose among samples, RGG
# keeps the one with the lowest predicted gap out of a batch of 8 (DESIGN.md, "RGG").
DEFAULT_SAMPLES = {"diffuser": 1, "rgg": 8, "rgg+": 8, "gap-rank": 8, "batch-gap": 8}
MAX_SAMPLES = 64                  # the largest candidate batch the references use (locomotion)


@dataclass(frozen=True)
class MethodParams:
    """Guidance and selection settings. ``lambda_`` is the paper's lambda (a Python keyword)."""

    alpha: float = DEFAULT_ALPHA
    beta: float = DEFAULT_BETA
    lambda_: float = DEFAULT_LAMBDA
    attribution: str = DEFAULT_ATTRIBUTION
    tv_mode: str = "first_order"  # RGG+: the official code's first-order TV gradient, or "exact"
    tv_knots: str = "all"         # RGG+: TV over all knots (paper) or the free (not inpainted) ones
    grad_at: str = "noisy"        # RGG: G read at the noisy plan (paper) or at the denoiser's x0 estimate
    t_stopgrad: int = DEFAULT_T_STOPGRAD  # no guidance at steps t < t_stopgrad (Diffuser: 2; the paper is silent)
    n_samples: int = 0            # 0: the method's default (DEFAULT_SAMPLES)
    gap_threshold: float = DEFAULT_GAP_THRESHOLD

    def __post_init__(self):
        for name in ("alpha", "beta", "lambda_"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name.rstrip('_')} must be a finite number >= 0, got {value!r}")
        if self.attribution not in ATTRIBUTIONS:
            raise ValueError(f"unknown attribution {self.attribution!r}; expected one of {ATTRIBUTIONS}")
        from rgg_ros.guidance.rgg_guidance import GRAD_AT, TV_KNOTS, TV_MODES

        if self.tv_mode not in TV_MODES or self.tv_knots not in TV_KNOTS:
            raise ValueError(f"tv_mode must be one of {TV_MODES} and tv_knots one of {TV_KNOTS}, "
                             f"got {self.tv_mode!r}, {self.tv_knots!r}")
        if self.grad_at not in GRAD_AT:
            raise ValueError(f"grad_at must be one of {GRAD_AT}, got {self.grad_at!r}")
        if not (isinstance(self.t_stopgrad, int) and self.t_stopgrad >= 0):
            raise ValueError(f"t_stopgrad must be an integer >= 0, got {self.t_stopgrad!r}")
        if not (isinstance(self.n_samples, int) and 0 <= self.n_samples <= MAX_SAMPLES):
            raise ValueError(f"n_samples must be an integer in [0, {MAX_SAMPLES}] (0: the method's "
                             f"default), got {self.n_samples!r}")
        g = self.gap_threshold
        if not (isinstance(g, (int, float)) and math.isfinite(g) and g >= 0):
            raise ValueError(f"gap_threshold must be a finite number >= 0 (0: the gap bundle's calibrated b), "
                             f"got {g!r}")

    def samples_for(self, method: str) -> int:
        return self.n_samples or DEFAULT_SAMPLES[method]


def gap_bundle_for(bundle) -> str | None:
    """The gap predictor shipped beside ``bundle`` (``<bundle>-gap``), if there is one."""
    from rgg_ros.guidance.gap_bundle import default_gap_bundle

    name = default_gap_bundle(str(Path(bundle)))  # Path: no trailing slash on a folder path
    try:
        resolve_bundle(name)
    except BundleError:
        return None
    return name


def _guidance(params: MethodParams, lam: float):
    from rgg_ros.guidance.rgg_guidance import RGGConfig

    return RGGConfig(alpha=params.alpha, beta=params.beta, lam=lam, attribution=params.attribution,
                     tv_mode=params.tv_mode, tv_knots=params.tv_knots, grad_at=params.grad_at,
                     t_stopgrad=params.t_stopgrad)


def _build(bundle, method: str, sampler: SamplerConfig, params: MethodParams, gap_bundle, data) -> Planner:
    """Every method loads through Planner.from_bundle; only RGG+ takes lambda. With a gap predictor
    (beside the bundle or named), plans of any method carry its predicted gap and attribution, so
    diagnostics can flag artifacts of unguided plans too; without one Diffuser is the bare model."""
    if method == "rgg+" and params.lambda_ <= 0:
        raise ValueError("method 'rgg+' needs lambda > 0 (lambda 0 is plain 'rgg')")
    lam = params.lambda_ if method == "rgg+" else 0.0
    return Planner.from_bundle(bundle, sampler, method=method, gap_bundle=gap_bundle,
                               guidance=_guidance(params, lam), data=data)


NEEDS_GAP_PREDICTOR = ("rgg", "rgg+")
# Baselines for the evaluation commands, not offered by the nodes: DG needs a `<bundle>-dg`
# discriminator, the rankings need the dataset (``data``) at planning time.
COMMAND_ONLY = ("dg", "realism", "rarity", "knn")


def available_methods(bundle) -> list[str]:
    """Methods this bundle can plan with, weakest first. Raises BundleError for a missing bundle."""
    resolve_bundle(bundle)
    has_gap = gap_bundle_for(bundle) is not None
    return [m for m in METHODS if has_gap or m not in NEEDS_GAP_PREDICTOR]


def requestable_methods(bundle) -> list[str]:
    """Every method a caller may ask for: the available ones, then those on request."""
    return available_methods(bundle) + list(ON_REQUEST)


def best_method(bundle) -> str:
    return available_methods(bundle)[-1]


def sampler_config(sampler: str, n_steps: int = 0) -> SamplerConfig:
    """The sampler settings as nodes and commands spell them: n_steps 0 walks every step."""
    if not isinstance(n_steps, int) or n_steps < 0:
        raise ValueError(f"n_steps must be an integer >= 0 (0: every diffusion step), got {n_steps!r}")
    if sampler == "ddpm" and n_steps:
        raise ValueError(f"n_steps={n_steps} needs sampler 'ddim'; ddpm walks every diffusion step (n_steps 0)")
    return SamplerConfig(sampler, n_steps or None)


AUTO_GAP_BUNDLE = "auto"  # make_planner's default: the gap predictor beside the bundle, if any


def make_planner(bundle, method: str = "diffuser", sampler: SamplerConfig | None = None,
                 gap_bundle=AUTO_GAP_BUNDLE, data=None, **params) -> Planner:
    """A planner for ``bundle`` with ``method``; ``params`` are MethodParams fields (``lambda_``).

    ``gap_bundle``: "auto" (the ``<bundle>-gap`` beside it, when there is one), None (no gap
    predictor) or a bundle path; ``data``: the dataset of the realism / rarity / knn rankings
    (default data/<env>.npz). Raises ValueError naming the available methods when ``method`` is
    not one of them, and when the sampler asks for more steps than the bundle's diffusion has.
    """
    known = METHODS + ON_REQUEST + COMMAND_ONLY
    if method not in known:
        raise ValueError(f"unknown method {method!r}; expected one of {known}")
    gap = gap_bundle_for(bundle) if gap_bundle == AUTO_GAP_BUNDLE else gap_bundle
    if gap_bundle == AUTO_GAP_BUNDLE:
        available = requestable_methods(bundle)
        if method not in available + list(COMMAND_ONLY):
            raise ValueError(f"method {method!r} is not available for bundle {bundle!s}; "
                             f"available: {', '.join(available)}")
    elif method in NEEDS_GAP_PREDICTOR and gap is None:
        raise ValueError(f"method {method!r} needs a gap predictor bundle")
    sampler = sampler or SamplerConfig()
    planner = _build(bundle, method, sampler, MethodParams(**params), gap, data)
    n_timesteps = planner.config.diffusion.n_timesteps
    if sampler.n_steps is not None and not 1 <= sampler.n_steps <= n_timesteps:
        raise ValueError(f"n_steps={sampler.n_steps}: bundle {bundle!s} has {n_timesteps} diffusion steps")
    return planner
