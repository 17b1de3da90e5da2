"""How much memory a planner configuration needs, estimated from its sizes before anything is allocated.

A bundle's sizes are range-checked one by one (``rgg_ros.bundle_schema.LIMITS``), but sizes inside
their limits still multiply: 4,096 knots of a 512-wide, 8-level U-Net sampled for 64 candidates
need hundreds of GB. This module counts, from the shapes alone, what the planner holds (the
networks' parameters, twice while a bundle's weights are read into them) and the peak of what a
plan allocates (the activations of ``candidates x knots x channels`` per U-Net level, all of them
kept for the backward pass where guidance takes gradients), so a configuration that cannot fit is
refused by name instead of growing the process until the kernel kills it.

The estimate is an upper bound of the planner's own memory above the interpreter's (torch's
libraries and the process baseline are not in it); a test holds it within 4x of the measured
peak of real configurations. Plain python: no torch, no ROS.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

FLOAT_BYTES = 4          # every network and plan is float32
MB = 1 << 20
# Live activations per plan of one eager forward pass without gradients, in units of the
# (channels x knots) of each U-Net level: the skip kept for the up path, the block's input,
# its convolution and normalization outputs, the time-feature sum and the residual (a few
# freed only when the next is made), the up path's concatenation of two levels.
NO_GRAD_ACTIVATIONS = 8
# Kept per plan for one backward pass, in the same units: every Conv1dBlock saves its input,
# convolution output and normalization output (3 per block, 2 blocks per residual block, 2 to 4
# residual blocks a level with the up path's doubled input), plus the gradients of the backward
# pass itself.
AUTOGRAD_ACTIVATIONS = 32
# A gradient of a gradient (RGG+ with the exact TV: create_graph) keeps the first backward's graph
# too and walks it again; measured on a U-Net of 256 knots it keeps little more than the first-order
# guide, so half as much again bounds it.
SECOND_ORDER_FACTOR = 1.5
# Tensors of plan size the sampler holds beside the network (x, noise, the guide's gradient,
# the model's prediction, the inpainted conditions)
PLAN_COPIES = 6


@dataclass(frozen=True)
class UNetShape:
    """The temporal U-Net's sizes (``rgg_ros.diffusion.unet.UNetConfig`` and the plan it runs on)."""

    knots: int                    # planned states per plan (horizon / stride)
    transition_dim: int           # values per knot (actions + observations)
    dim: int                      # channels of the first level and the time embedding
    dim_mults: tuple[int, ...]    # channel multiplier per level
    kernel_size: int

    @property
    def channels(self) -> list[int]:
        return [self.dim * m for m in self.dim_mults]

    @property
    def lengths(self) -> list[int]:
        """Knots at each level: every level but the last halves them."""
        return [max(1, self.knots >> level) for level in range(len(self.dim_mults))]


@dataclass(frozen=True)
class HeadShape:
    """The gap predictor's (and value function's) mid part and MLP head on a U-Net's down path."""

    mid_divisors: tuple[int, int] = (2, 4)
    head_hidden_div: int = 2


@dataclass(frozen=True)
class Workload:
    """What a plan runs: candidates drawn together and the networks the method takes gradients of."""

    candidates: int
    guide_gap: bool = False          # the sampling takes gradients of the gap predictor (RGG, RGG+)
    guide_value: bool = False        # ... of the value function (value-guided Diffuser, RGG on locomotion)
    second_order: bool = False       # RGG+ with the exact TV: the gradient of an attribution's gradient
                                     # (its first-order TV and finite differences take one pass at a time)
    guide_through_denoiser: bool = False   # RGG's grad_at "denoised": the gradient goes through the U-Net too
    restorations: int = 0            # gap-rank: restorations per candidate (its Monte Carlo samples)
    restoration_chunk: int = 512     # plans x restorations per denoiser call
    gap_net: HeadShape | None = None     # a gap predictor loaded beside the model (on the model's down path)
    value_net: tuple[UNetShape, HeadShape] | None = None   # a value function (its own down path)

    def __post_init__(self):
        if self.guide_gap and self.gap_net is None:
            raise ValueError("guide_gap needs the gap predictor's shape (gap_net)")
        if self.guide_value and self.value_net is None:
            raise ValueError("guide_value needs the value function's shape (value_net)")


@dataclass(frozen=True)
class MemoryEstimate:
    """Bytes a planner needs: its weights (``loading``: twice them while a bundle is read) and the
    peak of one plan (``phases``: sampling, restoration, scoring)."""

    weights: int
    phases: dict[str, int] = field(default_factory=dict)

    @property
    def planning(self) -> int:
        return max(self.phases.values(), default=0)

    @property
    def total(self) -> int:
        return self.weights + max(self.weights, self.planning)

    @property
    def total_mb(self) -> float:
        return self.total / MB

    def describe(self) -> str:
        parts = ", ".join(f"{name} {b / MB:,.0f} MB" for name, b in sorted(self.phases.items(), key=lambda kv: -kv[1]))
        return f"{self.total_mb:,.0f} MB (weights {self.weights / MB:,.0f} MB; peak of a plan: {parts})"


class MemoryLimitError(ValueError):
    """A configuration whose estimated memory exceeds the limit it is built under."""


# ---------------------------------------------------------------------- parameters
def _conv(c_in: int, c_out: int, kernel: int) -> int:
    return c_in * c_out * kernel + c_out


def _conv_block(c_in: int, c_out: int, kernel: int) -> int:
    return _conv(c_in, c_out, kernel) + 2 * c_out          # + GroupNorm's scale and shift


def _residual_block(c_in: int, c_out: int, embed: int, kernel: int) -> int:
    residual = _conv(c_in, c_out, 1) if c_in != c_out else 0
    return _conv_block(c_in, c_out, kernel) + _conv_block(c_out, c_out, kernel) + embed * c_out + c_out + residual


def _time_mlp(dim: int) -> int:
    return dim * 4 * dim + 4 * dim + 4 * dim * dim + dim


def _down_path(u: UNetShape) -> int:
    dims = [u.transition_dim, *u.channels]
    n = _time_mlp(u.dim)
    for level, (c_in, c_out) in enumerate(zip(dims[:-1], dims[1:])):
        n += _residual_block(c_in, c_out, u.dim, u.kernel_size) + _residual_block(c_out, c_out, u.dim, u.kernel_size)
        if level < len(u.dim_mults) - 1:
            n += _conv(c_out, c_out, 3)                     # Downsample1d
    return n


def unet_parameters(u: UNetShape) -> int:
    """Parameters of the temporal U-Net (``rgg_ros.diffusion.unet.TemporalUNet``)."""
    dims = [u.transition_dim, *u.channels]
    pairs = list(zip(dims[:-1], dims[1:]))
    n = _down_path(u) + 2 * _residual_block(dims[-1], dims[-1], u.dim, u.kernel_size)
    for c_in, c_out in reversed(pairs[1:]):
        n += (_residual_block(2 * c_out, c_in, u.dim, u.kernel_size) + _residual_block(c_in, c_in, u.dim, u.kernel_size)
              + c_in * c_in * 4 + c_in)                     # Upsample1d: a transposed convolution
    return n + _conv_block(dims[1], dims[1], u.kernel_size) + _conv(dims[1], u.transition_dim, 1)


def _halved(length: int) -> int:
    return (length - 1) // 2 + 1     # a stride-2, kernel-3, padding-1 convolution


def _mid_sizes(u: UNetShape, h: HeadShape) -> tuple[int, int, int, int]:
    """(c1, c2, length of c1's features, the head's input width)."""
    mid = u.channels[-1]
    c1, c2 = mid // h.mid_divisors[0], mid // h.mid_divisors[1]
    length = u.lengths[-1]
    return c1, c2, length, c2 * _halved(_halved(length))


def head_parameters(u: UNetShape, h: HeadShape) -> int:
    """Parameters of a gap predictor / value function on ``u``'s down path, the copied down path
    included (``rgg_ros.guidance.gap_predictor.GapPredictor``). Its head is fully connected over
    the flattened features, so this grows with the square of the knots."""
    c1, c2, _, fc = _mid_sizes(u, h)
    mid = u.channels[-1]
    hidden = fc // h.head_hidden_div
    return (_down_path(u) + _residual_block(mid, c1, u.dim, u.kernel_size) + _conv(c1, c1, 3)
            + _residual_block(c1, c2, u.dim, u.kernel_size) + _conv(c2, c2, 3)
            + (fc + u.dim) * hidden + hidden + hidden + 1)


# ---------------------------------------------------------------------- activations
def _level_units(u: UNetShape) -> int:
    """Channels x knots summed over the levels: the activation size of one plan, one pass."""
    return sum(c * k for c, k in zip(u.channels, u.lengths)) + u.transition_dim * u.knots


def _head_units(u: UNetShape, h: HeadShape) -> int:
    """The same for a gap predictor / value function: its down path plus its mid blocks."""
    c1, c2, length, fc = _mid_sizes(u, h)
    down = sum(c * k for c, k in zip(u.channels, u.lengths)) + u.transition_dim * u.knots
    return down + c1 * length + c2 * _halved(length) + fc


def estimate_memory(model: UNetShape, work: Workload) -> MemoryEstimate:
    """The estimate for planning with the model ``model`` as ``work`` says."""
    weights = unet_parameters(model)
    if work.gap_net is not None:
        weights += head_parameters(model, work.gap_net)
    if work.value_net is not None:
        value_unet, value_head = work.value_net
        # built on a whole U-Net of its own, of which it keeps the down path
        weights += head_parameters(value_unet, value_head) + unet_parameters(value_unet)
    n = work.candidates
    plan = model.knots * model.transition_dim
    denoise = NO_GRAD_ACTIVATIONS * _level_units(model)
    guide = 0
    if work.guide_gap:
        guide += AUTOGRAD_ACTIVATIONS * _head_units(model, work.gap_net)
    if work.guide_value:
        guide += AUTOGRAD_ACTIVATIONS * _head_units(*work.value_net)
    if work.second_order:
        guide *= SECOND_ORDER_FACTOR
    if work.guide_through_denoiser:
        guide += AUTOGRAD_ACTIVATIONS * _level_units(model)
    phases = {"sampling": n * (max(denoise, guide) + PLAN_COPIES * plan)}
    if work.restorations:
        rows = n * work.restorations
        # the perturbed and the restored plans of every row, and one chunk through the denoiser
        phases["restoration"] = rows * 3 * plan + min(rows, work.restoration_chunk) * (denoise + PLAN_COPIES * plan)
    if work.gap_net is not None:
        # every candidate's gap without gradients; the kept plan's attribution (RGG+'s pick: all) with
        scored = n if work.second_order else 1
        phases["scoring"] = (n * NO_GRAD_ACTIVATIONS * _head_units(model, work.gap_net)
                             + scored * AUTOGRAD_ACTIVATIONS * _head_units(model, work.gap_net))
    return MemoryEstimate(weights=weights * FLOAT_BYTES, phases={k: v * FLOAT_BYTES for k, v in phases.items()})


def check_memory(estimate: MemoryEstimate, limit_mb: float, what: str) -> None:
    """MemoryLimitError naming ``what`` and the estimate's parts when it exceeds ``limit_mb``."""
    if estimate.total_mb > limit_mb:
        raise MemoryLimitError(f"{what} needs an estimated {estimate.describe()}, more than max_memory_mb "
                               f"{limit_mb:,.0f}; plan fewer candidates or use a smaller model, or raise max_memory_mb")


# ---------------------------------------------------------------------- the machine's default
MEMINFO = "/proc/meminfo"
# The share of the memory available at start-up a planner may take by default: the rest is the
# other processes' (a simulator, a recorder, the robot's own stack).
DEFAULT_SHARE = 0.5


def available_memory_mb(meminfo: str = MEMINFO) -> float:
    """Memory available for new allocations (Linux's MemAvailable), else the machine's physical memory."""
    try:
        with open(meminfo) as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) / 1024     # kB
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / MB
    except (ValueError, OSError, AttributeError):
        return math.inf    # no way to know: the limit is then what max_memory_mb says


def default_memory_limit_mb(meminfo: str = MEMINFO) -> float:
    """The limit when none is given: half of the memory this machine has available now."""
    return DEFAULT_SHARE * available_memory_mb(meminfo)


def resolve_limit_mb(max_memory_mb: float | None) -> float:
    """``max_memory_mb`` as a limit: None or 0 is the machine's default; a negative one is refused."""
    if max_memory_mb is None or max_memory_mb == 0:
        return default_memory_limit_mb()
    if not max_memory_mb > 0 or not math.isfinite(max_memory_mb):
        raise ValueError(f"max_memory_mb must be a finite number > 0 (0: half of the available memory), "
                         f"got {max_memory_mb!r}")
    return float(max_memory_mb)
