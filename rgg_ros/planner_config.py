"""The one planner configuration: sampler + guidance + selection, with every default in one place.

Nodes, commands, benchmarks and the evaluation build planners from a ``PlannerConfig`` (through
``rgg_ros.planner_factory.make_planner``) and write ``to_dict()`` beside their results, so a result always
says how its plans were drawn. Plain python: no torch, no ROS.

Defaults are what the evaluation shows to work best on the shipped Maze2D models (docs/findings.md):
``gap-rank`` (eight unguided DDIM-8 candidates, the one with the lowest measured restoration gap
kept) has the fewest wall contacts of the methods the node serves. alpha 2.0 is the guidance
scale RGG was tuned at for 8 DDIM steps; the paper's 0.05 is for 256 DDPM steps, where guidance
acts 32 times as often (a named deviation, ``alpha`` changes it).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace

SAMPLERS = ("ddpm", "ddim")
ATTRIBUTIONS = ("gradcam", "gradcam_relu", "saliency", "deeplift", "deeplift_captum")
# RGG+: the official code differentiates the attribution TV through first-order paths only
# ("first_order"); "exact" keeps the whole graph (create_graph=True); "finite_difference" is the exact
# gradient of a saliency map's TV as a central-difference Hessian-vector product (no second backward),
# "forward_difference" the same by a one-sided difference (half the extra gradients, about 0.3% of the
# TV term off instead of 0.03%).
TV_MODES = ("first_order", "exact", "finite_difference", "forward_difference")
FINITE_DIFFERENCE_TV = ("finite_difference", "forward_difference")
# Which knots the TV of the attribution map runs over: "all" is the paper's ||nabla M||; "free"
# leaves out the inpainted start and goal, which the sampler overwrites after every step.
TV_KNOTS = ("all", "free")
# Where G is read for the gradient: "noisy" G(tau^t, t) as the paper; "denoised" G(x0_hat, 0)
# through the denoiser's estimate of the clean plan (a named deviation, RGG only).
GRAD_AT = ("noisy", "denoised")
# How RGG / RGG+ pick among their candidates: "objective" is the official code's, the lowest
# -J + beta G + lambda TV (lambda 0 for RGG, J 0 without a value function); "gap_and_value" leaves
# lambda TV out (a named deviation: the pick before it matched the official one).
PICKS = ("objective", "gap_and_value")
ON_REJECTION = ("warn", "refuse")   # after max_replans: serve the best plan with WARN, or none
# How the networks run (rgg_ros.diffusion.inference_mode): "fast" (TorchScript traces and the
# small-batch convolution kernels), "eager" (plain modules), or "auto": fast where a domain plans
# at every control step (the traces' one-off cost is repaid within a few steps), eager where it
# plans once per goal. Not part of PlannerConfig: it does not change what a plan is, only how fast
# it is drawn.
INFERENCE_MODES = ("auto", "fast", "eager")
DEFAULT_INFERENCE = "auto"
MAX_SAMPLES = 64                 # the largest candidate batch the references use (locomotion)
MAX_REPLANS = 16
MAX_RESTORATIONS = 64            # gap-rank's Monte Carlo restorations per candidate (the paper's locomotion count)
# DDIM in 8 steps: the same Maze2D-Large score as DDPM over all 64 steps at a tenth of the time
DEFAULT_DDIM_STEPS = 8


def _finite_at_least(name: str, value, lo: float = 0.0) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < lo:
        raise ValueError(f"{name} must be a finite number >= {lo:g}, got {value!r}")


def _int_in(name: str, value, lo: int, hi: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {value!r}")


def _one_of(name: str, value, choices) -> None:
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; expected one of {', '.join(choices)}")


@dataclass(frozen=True)
class SamplerConfig:
    """How plans are drawn: DDPM over every diffusion step, or DDIM over ``n_steps``."""

    sampler: str = "ddim"
    n_steps: int = -1            # ddim steps; 0 walks every diffusion step (ddpm needs 0); -1: the
                                 # sampler's default (DEFAULT_DDIM_STEPS for ddim, every step for ddpm)

    def __post_init__(self):
        if self.n_steps is None:     # "every step", as the sampler spells it
            object.__setattr__(self, "n_steps", 0)
        if self.n_steps == -1:
            object.__setattr__(self, "n_steps", DEFAULT_DDIM_STEPS if self.sampler == "ddim" else 0)
        _one_of("sampler", self.sampler, SAMPLERS)
        _int_in("n_steps", self.n_steps, 0, 1 << 20)
        if self.sampler == "ddpm" and self.n_steps:
            raise ValueError(f"n_steps={self.n_steps} needs sampler 'ddim'; ddpm walks every diffusion step "
                             f"(n_steps 0)")

    @property
    def steps(self) -> int | None:
        """The sampler's step count, None for every step."""
        return self.n_steps or None


@dataclass(frozen=True)
class GuidanceConfig:
    """Gradient guidance before each denoising step: tau <- tau + alpha * Sigma * grad objective
    (eq. rgg; RGG+ adds lambda times the attribution map's TV, eq. rgg+)."""

    alpha: float = 2.0           # overall guide scale (see the module docstring)
    beta: float = 1.0            # weight of the restoration gap term (paper's Maze2D value)
    lambda_: float = 3.0         # RGG+ only: weight of the attribution TV (paper's Maze2D-Large)
    attribution: str = "gradcam"  # the paper's map for Maze2D and block stacking
    tv_mode: str = "first_order"
    tv_knots: str = "all"
    grad_at: str = "noisy"
    pick: str = "objective"      # RGG / RGG+: the candidate kept (see PICKS)
    n_guide_steps: int = 2       # Diffuser's value-guidance defaults
    t_stopgrad: int = 2          # no guidance at diffusion steps t < t_stopgrad

    def __post_init__(self):
        for name in ("alpha", "beta", "lambda_"):
            _finite_at_least(name.rstrip("_"), getattr(self, name))
        _one_of("attribution", self.attribution, ATTRIBUTIONS)
        _one_of("tv_mode", self.tv_mode, TV_MODES)
        _one_of("tv_knots", self.tv_knots, TV_KNOTS)
        if self.tv_mode in FINITE_DIFFERENCE_TV and self.attribution != "saliency":
            raise ValueError(f"tv_mode {self.tv_mode!r} needs attribution 'saliency' (whose map is |dG/dtau|, "
                             f"so its TV gradient is a Hessian-vector product), not {self.attribution!r}")
        _one_of("grad_at", self.grad_at, GRAD_AT)
        _one_of("pick", self.pick, PICKS)
        _int_in("n_guide_steps", self.n_guide_steps, 1, 100)
        _int_in("t_stopgrad", self.t_stopgrad, 0, 1 << 20)


@dataclass(frozen=True)
class SelectionConfig:
    """How many candidates are drawn, and what happens to a plan whose gap is above b."""

    n_samples: int = 0        # 0: the method's default (registry)
    gap_threshold: float = 0.0   # b; 0: the gap bundle's calibrated b, else FALLBACK_GAP_THRESHOLD
    max_replans: int = 0         # resample up to this many times while the gap exceeds b
    on_rejection: str = "warn"   # after the last replan: "warn" serves the best plan, "refuse" none
    restorations: int = 0        # gap-rank: restorations per candidate its gap is measured with; 0: the domain's
    restoration_steps: int = 0   # gap-rank: DDIM steps of each restoration; 0: the domain's

    def __post_init__(self):
        _int_in("n_samples", self.n_samples, 0, MAX_SAMPLES)
        _int_in("restorations", self.restorations, 0, MAX_RESTORATIONS)
        _int_in("restoration_steps", self.restoration_steps, 0, 1 << 10)
        _finite_at_least("gap_threshold", self.gap_threshold)
        _int_in("max_replans", self.max_replans, 0, MAX_REPLANS)
        _one_of("on_rejection", self.on_rejection, ON_REJECTION)


FALLBACK_GAP_THRESHOLD = 1.0     # b when neither the config nor the gap bundle gives one


def gap_rank_config(gap_config, selection: SelectionConfig):
    """The domain's gap reading (a ``GapConfig``) with the restorations and their steps that
    ``selection`` sets (0 keeps the domain's)."""
    return replace(gap_config, n_samples=selection.restorations or gap_config.n_samples,
                   n_steps=selection.restoration_steps or gap_config.n_steps)


@dataclass(frozen=True)
class PlannerConfig:
    method: str = "gap-rank"
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    guidance: GuidanceConfig = field(default_factory=GuidanceConfig)
    selection: SelectionConfig = field(default_factory=SelectionConfig)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "PlannerConfig":
        """The inverse of to_dict; unknown keys are refused by name."""
        parts = {"sampler": SamplerConfig, "guidance": GuidanceConfig, "selection": SelectionConfig}
        unknown = set(d) - {"method", *parts}
        if unknown:
            raise ValueError(f"unknown planner config keys: {', '.join(sorted(unknown))}")
        kwargs = {"method": d["method"]} if "method" in d else {}
        for key, part in parts.items():
            if key in d:
                names = {f.name for f in fields(part)}
                bad = set(d[key]) - names
                if bad:
                    raise ValueError(f"unknown {key} keys: {', '.join(sorted(bad))}")
                kwargs[key] = part(**d[key])
        return cls(**kwargs)

    def with_flat(self, **values) -> "PlannerConfig":
        """A copy with fields given flat (``alpha=``, ``n_steps=``, ``method=``...), as the node's
        parameters and the commands' flags name them."""
        out, rest = self, dict(values)
        if "method" in rest:
            out = replace(out, method=rest.pop("method"))
        for key in ("sampler", "guidance", "selection"):
            part = getattr(out, key)
            mine = {f.name: rest.pop(f.name) for f in fields(part) if f.name in rest}
            if mine:
                out = replace(out, **{key: replace(part, **mine)})
        if rest:
            raise ValueError(f"unknown planner settings: {', '.join(sorted(rest))}")
        return out


@dataclass(frozen=True)
class Preset:
    """A named set of planner settings (flat names, as ``with_flat`` takes them) laid over a
    domain's defaults; settings given beside it win."""

    name: str
    settings: tuple[tuple[str, object], ...]
    purpose: str

    def apply(self, config: PlannerConfig) -> PlannerConfig:
        return config.with_flat(**dict(self.settings))


# "fast": gap-rank within Nav2's 1 Hz replanning on one loaded core (docs/methods.md#the-fast-preset:
# settings chosen on tuning seeds, scored on others).
PRESETS: dict[str, Preset] = {p.name: p for p in (
    Preset("fast", (("method", "gap-rank"), ("n_samples", 8), ("restorations", 2), ("restoration_steps", 4)),
           "gap-rank in about a quarter of the time: 2 restorations of 4 DDIM steps per candidate instead of 10 of 8"),
)}


def preset_config(name: str, config: PlannerConfig) -> PlannerConfig:
    """``config`` with the preset ``name`` laid over it ('' : unchanged); ValueError naming the presets."""
    if not name:
        return config
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; expected one of {', '.join(PRESETS)} (or '' for none)")
    return PRESETS[name].apply(config)


def flat_defaults() -> dict:
    """Every setting by its flat name with its default (the node declares its parameters from it)."""
    cfg = PlannerConfig()
    out = {"method": cfg.method}
    for key in ("sampler", "guidance", "selection"):
        out |= asdict(getattr(cfg, key))
    return out
