"""Inference through TorchScript traces: the planner's networks without Python's per-layer overhead.

At a control step's sizes (eight candidates, horizon 32, 16-128 channels) a pass through the
temporal U-Net or the value function costs mostly Python and dispatch overhead per layer, not
arithmetic. A trace of the same module runs the same ATen operations on the same weights (shared,
not copied, so training or loading in place is seen) and returns bit-identical results, faster by
about a quarter to a third (``rgg bench plan`` times both side by side).

A trace records the shapes it saw, so there is one per input signature (shapes, dtypes, whether
the input needs a gradient), made once a signature has been called ``TRACE_AFTER_CALLS`` times:
a planner used for one or two plans never pays for tracing. A module runs eagerly wherever a
trace could not stand in for it: in training mode, with forward hooks on it or below it (DeepLIFT's
rescale rule swaps nonlinearities by hooks), inside ``eager_inference`` (Grad-CAM differentiates an
inner activation), while it is itself being traced, or for an input off the CPU (the overhead a
trace removes is the CPU's; a planner on another device runs eagerly anyway).
"""
from __future__ import annotations

import warnings
import weakref
from contextlib import contextmanager

import torch
from torch import nn

# calls of one input signature before it is traced: the third call. A control step calls the
# denoiser once per denoising step and the value function once per guide step (both traced within
# the first plan), the rankings once per plan (traced at the third)
TRACE_AFTER_CALLS = 3

# traces kept per module: a node whose candidate count is changed at run time meets new batch sizes,
# and each trace holds its own graph; the least recently used goes first
MAX_TRACES = 8

# per module: signature -> calls so far (int) or its trace, least recently used first. Kept outside
# the module so that deepcopy, state_dict and pickling never see a trace bound to another module's
# weights.
_TRACES: "weakref.WeakKeyDictionary[nn.Module, dict]" = weakref.WeakKeyDictionary()
_EAGER: "weakref.WeakSet[nn.Module]" = weakref.WeakSet()
_TREES: "weakref.WeakKeyDictionary[nn.Module, list]" = weakref.WeakKeyDictionary()


class TracedInference:
    """Mixin for modules whose ``forward(x, t)`` is ``forward_eager(x, t)``: runs it through a trace
    when ``traced_inference`` is on and a trace can stand in for it."""

    traced_inference: bool = False   # off by default: training and tests see the plain module

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        # traces save CPU dispatch overhead; off the CPU the module runs eagerly
        if self.traced_inference and x.device.type == "cpu" and _trace_applies(self):
            return _traced_call(self, x, t)
        return self.forward_eager(x, t)


def set_traced_inference(module: nn.Module, on: bool = True) -> None:
    """Switch tracing on or off for every TracedInference module in ``module``."""
    for m in module.modules():
        if isinstance(m, TracedInference):
            m.traced_inference = bool(on)
            if not on:
                _TRACES.pop(m, None)


@contextmanager
def eager_inference(module: nn.Module):
    """Run ``module`` eagerly inside the block (for callers that read or differentiate its inner
    activations, which a trace does not expose)."""
    added = module not in _EAGER
    _EAGER.add(module)
    try:
        yield module
    finally:
        if added:
            _EAGER.discard(module)


def _has_hooks(module: nn.Module) -> bool:
    # the module tree is listed once: a trace is only right for the tree it recorded anyway
    tree = _TREES.get(module)
    if tree is None:
        tree = _TREES[module] = list(module.modules())
    return any(m._forward_hooks or m._forward_pre_hooks for m in tree)


def _trace_applies(module: nn.Module) -> bool:
    return not (module.training or module in _EAGER or torch.jit.is_tracing() or _has_hooks(module))


def _signature(x: torch.Tensor, t: torch.Tensor) -> tuple:
    needs_grad = torch.is_grad_enabled() and (x.requires_grad or t.requires_grad)
    return tuple(x.shape), x.dtype, tuple(t.shape), t.dtype, needs_grad


def _traced_call(module: nn.Module, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    traces = _TRACES.setdefault(module, {})
    key = _signature(x, t)
    entry = traces.pop(key, 0)
    if isinstance(entry, int):
        if entry + 1 < TRACE_AFTER_CALLS:
            traces[key] = entry + 1
            return module.forward_eager(x, t)
        traced = [k for k, v in traces.items() if not isinstance(v, int)]
        for k in traced[:max(0, len(traced) - MAX_TRACES + 1)]:
            del traces[k]
        entry = _trace(module, x, t)
    traces[key] = entry      # now the most recently used
    return entry.forward_eager(x, t)


def _trace(module: nn.Module, x: torch.Tensor, t: torch.Tensor):
    # TorchScript's deprecation notice, and its warnings that a shape check inside GroupNorm is
    # recorded as a constant: true, and why there is one trace per input shape
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return torch.jit.trace_module(module, {"forward_eager": (x, t)}, check_trace=False)
