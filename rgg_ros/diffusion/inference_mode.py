"""How the planner's networks run: "fast" (TorchScript traces and the small-batch convolution
kernels) or "eager" (plain PyTorch modules, as in training); "auto", the default, picks by domain.

Both compute the same networks with the same weights. "fast" removes Python's per-layer overhead
(bit-identical results, ``traced_inference``) and picks convolution kernels for small batches
(equal up to float rounding, ~1e-6, ``small_batch_conv``): a third to a half off a locomotion
control step on 2 CPU cores (``rgg bench plan`` times both). "eager" is how the locomotion results
recorded before "fast" existed were computed (their JSON has no ``inference`` key): a rerun with it
on the same machine repeats those episodes step for step; with "fast" a closed-loop episode can
drift from them by rounding, as it can from one CPU model to another.

Both "fast" measures are CPU measures (Python overhead per layer, oneDNN's small-batch kernels):
on any other device (``--device cuda``) a planner runs eagerly whatever the mode asks, and the
kernels and traces themselves also step aside for a tensor that is not on the CPU.
"""
from __future__ import annotations

import torch
from torch import nn

from rgg_ros.diffusion.small_batch_conv import set_small_batch_kernels
from rgg_ros.diffusion.traced_inference import set_traced_inference
from rgg_ros.planner_config import INFERENCE_MODES


def resolve_inference_mode(mode: str, closed_loop: bool, device=None) -> str:
    """"fast" or "eager" for ``mode``; "auto" is fast for a domain that plans at every control step
    (``closed_loop``), eager for one that plans once per goal (where a trace's one-off cost, up to
    a second at a plan's first calls, is more than it saves over a few plans). On a ``device``
    other than the CPU every mode is eager."""
    if mode not in INFERENCE_MODES:
        raise ValueError(f"unknown inference mode {mode!r}; expected one of {', '.join(INFERENCE_MODES)}")
    if device is not None and torch.device(device).type != "cpu":
        return "eager"
    if mode == "auto":
        return "fast" if closed_loop else "eager"
    return mode


def set_inference_mode(network, mode: str) -> None:
    """Run ``network`` (any object: those that are not modules are left alone) in ``mode``, "fast"
    or "eager"."""
    if mode not in ("fast", "eager"):
        raise ValueError(f"inference mode {mode!r}: resolve it first (resolve_inference_mode)")
    fast = mode == "fast"
    if isinstance(network, nn.Module):
        set_traced_inference(network, fast)
        set_small_batch_kernels(network, fast)
