import pytest
import torch
from torch import nn

from rgg_ros.diffusion.unet import TemporalUNet, UNetConfig
from rgg_ros.guidance.attribution import (ATTRIBUTIONS, attribution_map, attribution_tv, deeplift, deeplift_captum,
                                          gradcam, gradcam_relu, per_transition, saliency, saliency_tv_gradient)
from rgg_ros.guidance.gap_predictor import GapPredictor


class HandBuilt(nn.Module):
    """G(x) = sum_{c,k} w2[c, k] A[c, k] + b2 with features A = act(W1 x_k + b1) per knot k."""

    def __init__(self, k=6, c=4, hidden=5, linear=False, after_features=False):
        super().__init__()
        self.l1 = nn.Linear(c, hidden)
        self.act = nn.Identity() if linear else nn.Mish()
        # a nonlinearity between the features and G makes dG/dA depend on the plan
        self.head_act = nn.Mish() if after_features else nn.Identity()
        self.w2 = nn.Parameter(torch.randn(hidden, k))
        self.b2 = nn.Parameter(torch.randn(()))
        self.last_features = self.last_mid_output = None

    def forward(self, x, t):
        a = self.act(self.l1(x)).transpose(1, 2)  # (B, hidden, K)
        self.last_features = self.last_mid_output = a   # both Grad-CAM layers: the features
        return (self.w2 * self.head_act(a)).sum((1, 2)) + self.b2


@pytest.fixture
def x():
    torch.manual_seed(0)
    return torch.randn(3, 6, 4, requires_grad=True)


T0 = torch.zeros(3, dtype=torch.long)


@pytest.mark.parametrize("method", ATTRIBUTIONS)
def test_one_value_per_knot_and_per_transition_on_the_real_predictor(method):
    torch.manual_seed(0)
    predictor = GapPredictor(TemporalUNet(4, 16, UNetConfig(dim=8, dim_mults=(1, 2))))
    x = torch.randn(2, 16, 4, requires_grad=True)
    m, g = attribution_map(predictor, x, torch.full((2,), 3), method)
    assert m.shape == (2, 16) and g.shape == (2,)
    assert torch.all(m >= 0)
    assert per_transition(m).shape == (2, 15)


def test_deeplift_sums_to_the_output_difference_on_a_hand_built_model(x):
    torch.manual_seed(1)
    model = HandBuilt()
    m, g = deeplift(model, x, T0)
    # signed contributions (before abs) must add up to G(x) - G(0): DeepLIFT's completeness
    from rgg_ros.guidance import attribution as A
    refs = A._record_mish_inputs(model, torch.zeros_like(x), T0)
    with A._rescale_rule(model, refs):
        out = model(x, T0)
        (mult,) = torch.autograd.grad(out.sum(), x)
    torch.testing.assert_close((x * mult).sum((1, 2)), (model(x, T0) - model(torch.zeros_like(x), T0)))
    torch.testing.assert_close(m, (x * mult).abs().sum(-1))   # the map: |contributions| summed over channels


def test_saliency_of_a_linear_model_is_its_weights(x):
    torch.manual_seed(2)
    model = HandBuilt(linear=True)
    m, _ = saliency(model, x, T0)
    w = (model.w2.T @ model.l1.weight).abs().sum(-1)  # dG/dx_k = sum_c w2[c, k] W1[c, :]
    torch.testing.assert_close(m, w.expand(3, -1))


def test_gradcam_of_a_linear_model_is_the_weighted_features_abs_official_relu_selvaraju(x):
    torch.manual_seed(3)
    model = HandBuilt(linear=True)
    a = model.l1(x).transpose(1, 2)
    weights = model.w2.mean(dim=1)  # dG/dA[c, k] = w2[c, k], averaged over time
    weighted = (weights[None, :, None] * a).sum(1)
    assert (weighted < 0).any() and (weighted > 0).any()    # so abs and ReLU give different maps
    torch.testing.assert_close(gradcam(model, x, T0)[0], weighted.abs())
    torch.testing.assert_close(gradcam_relu(model, x, T0)[0], torch.relu(weighted))


def test_official_gradcam_upsamples_as_captum_does_and_reads_the_mid_output():
    torch.manual_seed(3)
    predictor = GapPredictor(TemporalUNet(4, 16, UNetConfig(dim=8, dim_mults=(1, 2))))
    x = torch.randn(2, 16, 4, requires_grad=True)
    m, g = gradcam(predictor, x, torch.full((2,), 3))
    a = predictor.last_mid_output
    assert a.shape[-1] < 16 and a is not predictor.last_features   # after the second down-sampling
    (grads,) = torch.autograd.grad(g.sum(), a)
    cam = (grads.mean(-1, keepdim=True) * a).sum(1, keepdim=True)
    # captum's LayerAttribution.interpolate is F.interpolate with torch's default corners (False)
    expected = torch.nn.functional.interpolate(cam, size=16, mode="linear").abs()[:, 0]
    torch.testing.assert_close(m, expected)


def test_captum_deeplift_on_a_mish_network_is_gradient_times_input(x):
    torch.manual_seed(3)
    model = HandBuilt()
    m, g = deeplift_captum(model, x, T0)
    (grads,) = torch.autograd.grad(model(x, T0).sum(), x)
    torch.testing.assert_close(m, (x * grads).abs().sum(-1))
    assert not torch.allclose(m, deeplift(model, x, T0)[0])   # the rescale rule is another map


def _tv_grad(model, x, method, exact):
    m, _ = attribution_map(model, x, T0, method, create_graph=exact)
    tv = attribution_tv(m)
    if not tv.requires_grad:  # first-order saliency: the map is a constant
        return torch.zeros_like(x)
    (g,) = torch.autograd.grad(tv.sum(), x, allow_unused=True)
    return torch.zeros_like(x) if g is None else g


@pytest.mark.parametrize("method", ["gradcam", "gradcam_relu", "deeplift"])
def test_exact_and_first_order_tv_gradients_agree_on_a_linear_model(x, method):
    torch.manual_seed(4)
    model = HandBuilt(linear=True)
    torch.testing.assert_close(_tv_grad(model, x, method, False), _tv_grad(model, x, method, True))


@pytest.mark.parametrize("method", ATTRIBUTIONS)
def test_exact_and_first_order_tv_gradients_differ_on_a_nonlinear_model(x, method):
    torch.manual_seed(5)
    # Grad-CAM's inner gradient is dG/dA: it only varies with the plan if G is nonlinear in A
    model = HandBuilt(after_features=method.startswith("gradcam"))
    first, exact = _tv_grad(model, x, method, False), _tv_grad(model, x, method, True)
    assert not torch.allclose(first, exact, atol=1e-6)
    if method == "saliency":  # first order treats |dG/dx| as a constant: no gradient at all
        assert torch.count_nonzero(first) == 0


@pytest.mark.parametrize("knots", [None, torch.tensor([1, 2, 3, 4])])
def test_the_finite_difference_tv_gradient_of_a_saliency_map_is_the_exact_one(x, knots):
    torch.manual_seed(5)
    model = HandBuilt()
    xe = x.detach().requires_grad_(True)
    m, _ = attribution_map(model, xe, T0, "saliency", create_graph=True)
    (exact,) = torch.autograd.grad(attribution_tv(m if knots is None else m[:, knots]).sum(), xe)
    xg = x.detach().requires_grad_(True)
    (grad_gap,) = torch.autograd.grad(model(xg, T0).sum(), xg)
    tv, fd = saliency_tv_gradient(model, x, T0, grad_gap, knots)
    torch.testing.assert_close(tv, attribution_tv(m if knots is None else m[:, knots]).detach())
    assert torch.count_nonzero(exact) > 0
    torch.testing.assert_close(fd, exact, rtol=1e-3, atol=1e-3 * exact.abs().max().item())
    # one-sided: from the gradient at hand, first-order accurate in the step
    tv1, forward = saliency_tv_gradient(model, x, T0, grad_gap, knots, central=False)
    torch.testing.assert_close(tv1, tv)
    assert ((forward - exact).norm() / exact.norm()).item() < 2e-2
    assert not torch.equal(forward, fd)


def test_gradcam_orders_agree_when_g_is_linear_in_the_features(x):
    torch.manual_seed(6)
    model = HandBuilt()  # nonlinear in x, but linear from the features A to G
    torch.testing.assert_close(_tv_grad(model, x, "gradcam", False), _tv_grad(model, x, "gradcam", True))


def test_tv_hand_computed():
    m = torch.tensor([[0.0, 1.0, 3.0, 2.0]])
    assert attribution_tv(m).item() == 1.0 + 2.0 + 1.0


def test_unknown_attribution_is_named():
    with pytest.raises(ValueError, match="unknown attribution 'lime'"):
        attribution_map(HandBuilt(), torch.zeros(1, 6, 4), torch.zeros(1, dtype=torch.long), "lime")
