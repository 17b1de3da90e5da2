"""Attribution maps M = E(G_psi(tau, t)) of the gap predictor and their total variation (RGG+).

Each method returns a non-negative map with one value per plan knot, (B, K), and G (B,) as the
plain predictor computes it (so a gradient of G taken from it is the true gradient, whatever rule
the map's own backward pass used):
- ``gradcam``: Grad-CAM as the official code computes it (captum's LayerGradCam on the gap
  predictor's mid part): channel weights are the length-averaged gradients of the mid part's
  output (after its second down-sampling), the weighted channel sum is linearly upsampled to K
  (``align_corners=False``), then its absolute value;
- ``gradcam_relu``: Grad-CAM as Selvaraju et al. define it, on the last mid block before its
  down-sampling, ReLU of the weighted sum, upsampled with ``align_corners=True``;
- ``saliency``: |dG / dtau| summed over the state channels;
- ``deeplift``: DeepLIFT's rescale rule against an all-zeros reference plan, with the rescale
  multiplier (f(x) - f(x_ref)) / (x - x_ref) on every Mish (the network's only nonlinearity),
  times (tau - tau_ref), abs, summed over channels;
- ``deeplift_captum``: what the official code's captum DeepLift computes for this network: captum
  has no rule for Mish, so its multipliers are the plain gradients and the map is
  |tau * dG/dtau| (gradient x input against the zero reference), summed over channels.

``create_graph`` decides how the RGG+ term is differentiated: False is the official code's
first-order variant (captum computes the inner gradients without a graph, so they act as
constants); True differentiates through the attribution itself ("exact"). With False the saliency
map does not depend on tau at all, so its TV gradient is zero: RGG+ with saliency is then RGG.
``saliency_tv_gradient`` gives the exact gradient of a saliency map's TV without a second backward
pass ("finite_difference"; "forward_difference" by a one-sided difference).
"""
from __future__ import annotations

from contextlib import contextmanager

import torch
import torch.nn.functional as F
from torch import nn

from rgg_ros.diffusion.traced_inference import eager_inference
from rgg_ros.planner_config import ATTRIBUTIONS  # noqa: E402  (one list of names)

# ||h u|| of the central difference in saliency_tv_gradient, in normalized plan units. On the shipped
# hopper-medium gap predictor its relative error against the exact gradient is about 1e-6 from 1e-3
# to 1e-1; a random-weight network (far less smooth than a trained one) needs 1e-3
FD_STEP = 1e-2


def _cam_weights_and_layer(predictor, x, t, create_graph: bool, layer: str):
    with eager_inference(predictor):   # a trace would not record the mid activations it reads
        g = predictor(x, t)
    a = getattr(predictor, layer)
    (grads,) = torch.autograd.grad(g.sum(), a, create_graph=create_graph, retain_graph=True)
    return grads.mean(dim=-1, keepdim=True), a, g


def gradcam(predictor, x: torch.Tensor, t: torch.Tensor, create_graph: bool = False):
    """Grad-CAM as the official code's captum LayerGradCam on the mid part; returns (map (B, K), G (B,))."""
    weights, a, g = _cam_weights_and_layer(predictor, x, t, create_graph, "last_mid_output")
    cam = (weights * a).sum(dim=1)
    return F.interpolate(cam[:, None], size=x.shape[1], mode="linear", align_corners=False)[:, 0].abs(), g


def gradcam_relu(predictor, x: torch.Tensor, t: torch.Tensor, create_graph: bool = False):
    """Grad-CAM (Selvaraju et al. 2017) on the last mid block, ReLU'd; returns (map (B, K), G (B,))."""
    weights, a, g = _cam_weights_and_layer(predictor, x, t, create_graph, "last_features")
    cam = F.relu((weights * a).sum(dim=1))
    return F.interpolate(cam[:, None], size=x.shape[1], mode="linear", align_corners=True)[:, 0], g


def saliency(predictor, x: torch.Tensor, t: torch.Tensor, create_graph: bool = False):
    """Saliency (Simonyan et al. 2014): |dG/dtau| summed over channels; returns (map, G)."""
    g = predictor(x, t)
    (grads,) = torch.autograd.grad(g.sum(), x, create_graph=create_graph, retain_graph=True)
    return grads.abs().sum(dim=-1), g


class _RescaleMish(torch.autograd.Function):
    """Mish whose backward is DeepLIFT's rescale multiplier instead of the derivative."""

    @staticmethod
    def forward(ctx, x, x_ref):
        ctx.save_for_backward(x, x_ref)
        return F.mish(x)

    @staticmethod
    def backward(ctx, grad_out):
        x, x_ref = ctx.saved_tensors
        delta = x - x_ref
        # where x sits at its reference the multiplier's limit is Mish's derivative
        sp = torch.tanh(F.softplus(x))
        slope = sp + x * (1 - sp * sp) * torch.sigmoid(x)
        safe = delta.abs() > 1e-6
        multiplier = torch.where(safe, (F.mish(x) - F.mish(x_ref)) / torch.where(safe, delta, 1.0), slope)
        return grad_out * multiplier, None


@contextmanager
def _rescale_rule(module: nn.Module, reference_inputs: list[torch.Tensor]):
    """Swap every Mish for the rescale-rule Mish, fed the recorded reference input of that call."""
    mishes = [m for m in module.modules() if isinstance(m, nn.Mish)]
    calls = iter(reference_inputs)
    hooks = [m.register_forward_hook(lambda _m, inp, _out: _RescaleMish.apply(inp[0], next(calls)))
             for m in mishes]
    try:
        yield
    finally:
        for h in hooks:
            h.remove()


def _record_mish_inputs(module: nn.Module, x: torch.Tensor, t: torch.Tensor) -> list[torch.Tensor]:
    recorded: list[torch.Tensor] = []
    hooks = [m.register_forward_hook(lambda _m, inp, _out: recorded.append(inp[0].detach()))
             for m in module.modules() if isinstance(m, nn.Mish)]
    try:
        with torch.no_grad():
            module(x, t)
    finally:
        for h in hooks:
            h.remove()
    return recorded


def deeplift(predictor, x: torch.Tensor, t: torch.Tensor, create_graph: bool = False):
    """DeepLIFT rescale rule (Shrikumar et al. 2017) against tau_ref = 0; returns (map, G)."""
    reference = torch.zeros_like(x)
    ref_inputs = _record_mish_inputs(predictor, reference, t)
    with _rescale_rule(predictor, ref_inputs):
        g_rescaled = predictor(x, t)
        (mult,) = torch.autograd.grad(g_rescaled.sum(), x, create_graph=create_graph)
    # G from a pass without the rescale rule: its backward is the true derivative, which the RGG
    # term of eq. rgg+ needs (the official code reads G from a separate plain forward pass too)
    return ((x - reference) * mult).abs().sum(dim=-1), predictor(x, t)


def deeplift_captum(predictor, x: torch.Tensor, t: torch.Tensor, create_graph: bool = False):
    """The official code's captum DeepLift on a Mish network (gradient x input, tau_ref = 0); returns (map, G)."""
    g = predictor(x, t)
    (grads,) = torch.autograd.grad(g.sum(), x, create_graph=create_graph, retain_graph=True)
    return (x * grads).abs().sum(dim=-1), g


METHODS = {"gradcam": gradcam, "gradcam_relu": gradcam_relu, "saliency": saliency, "deeplift": deeplift,
           "deeplift_captum": deeplift_captum}


def attribution_map(predictor, x: torch.Tensor, t: torch.Tensor, method: str = "gradcam",
                    create_graph: bool = False):
    """M = E(G_psi(tau, t)) for the named method; returns (map (B, K), G (B,))."""
    try:
        fn = METHODS[method]
    except KeyError:
        raise ValueError(f"unknown attribution {method!r}; expected one of {ATTRIBUTIONS}") from None
    return fn(predictor, x, t, create_graph=create_graph)


def attribution_tv(m: torch.Tensor) -> torch.Tensor:
    """||nabla M|| of eq. rgg+: total variation sum_h |M[h+1] - M[h]| per plan, (B,)."""
    return (m[:, 1:] - m[:, :-1]).abs().sum(dim=-1)


def saliency_tv_gradient(predictor, x: torch.Tensor, t: torch.Tensor, grad_gap: torch.Tensor,
                         knots: torch.Tensor | None = None, step: float = FD_STEP,
                         central: bool = True) -> tuple[torch.Tensor, torch.Tensor]:
    """(||nabla M||, its gradient d ||nabla M|| / d tau) for the saliency map M = sum_c |dG/dtau|
    (eq. rgg+), the gradient without a second backward pass.

    With g = dG/dtau, d TV(M(g)) / d tau = H u where H = d g / d tau is G's (symmetric) Hessian and
    u = d TV / d g; H u is the directional derivative of g along u, here the central difference
    (g(tau + h u) - g(tau - h u)) / 2h with ||h u|| = ``step``: one more gradient of G, at twice the
    batch, instead of a backward pass through the first one. ``central=False`` takes the one-sided
    (g(tau + h u) - g(tau)) / h from the ``grad_gap`` already at hand: one gradient at the batch, not
    twice it. ``knots``: the knots the TV runs over (None: all)."""
    g = grad_gap.detach().requires_grad_(True)
    m = g.abs().sum(dim=-1)
    if knots is not None:
        m = m[:, knots]
    tv = attribution_tv(m)
    (u,) = torch.autograd.grad(tv.sum(), g)
    # a plan whose u is zero gets a zero gradient: both shifted plans are itself
    h = step / u.flatten(1).norm(dim=1).clamp_min(1e-12).reshape(-1, *([1] * (x.dim() - 1)))
    x = x.detach()
    if not central:
        shifted = (x + h * u).requires_grad_(True)
        (g_shifted,) = torch.autograd.grad(predictor(shifted, t).sum(), shifted)
        return tv.detach(), (g_shifted - grad_gap.detach()) / h
    shifted = torch.cat([x + h * u, x - h * u]).requires_grad_(True)
    (g_shifted,) = torch.autograd.grad(predictor(shifted, torch.cat([t, t])).sum(), shifted)
    return tv.detach(), (g_shifted[: len(x)] - g_shifted[len(x):]) / (2 * h)


def per_transition(m: torch.Tensor) -> torch.Tensor:
    """One attribution value per transition h -> h+1: the mean of its two knots, (B, K-1)."""
    return 0.5 * (m[:, 1:] + m[:, :-1])
