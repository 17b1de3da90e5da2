import numpy as np
import pytest
import torch

from rgg_ros.guidance.gap_predictor import GapPredictor
from rgg_ros.guidance.rgg_guidance import RGGGuide
from rgg_ros.planner_factory import planner_from
from rgg_ros.planner_factory import load_planner
from rgg_ros.planner_config import GuidanceConfig, PlannerConfig, SamplerConfig

START = np.array([-1.0, -1.0, 0.0, 0.0])
GOAL = np.array([1.0, 1.0])


@pytest.fixture(scope="module")
def base(tiny_bundle):
    return load_planner(tiny_bundle)


def _planner(base, method, **guidance):
    torch.manual_seed(0)
    predictor = GapPredictor(base.diffusion.model).eval()
    cfg = PlannerConfig(method=method, sampler=SamplerConfig("ddpm"), guidance=GuidanceConfig(**guidance))
    return planner_from(base, cfg, predictor, "test")


class LeftwardGap(torch.nn.Module):
    """A stand-in gap predictor that does not depend on t: high when the plan's mean x is high.

    With it, "lower predicted gap" has one meaning at every diffusion step, so the test checks
    the guidance plumbing (sign, scale, conditioning), not how well a predictor was trained.
    """

    last_features = last_mid_output = None

    def forward(self, x, t):
        self.last_features = self.last_mid_output = x.transpose(1, 2)  # (B, C, K): Grad-CAM reads these
        return self.last_features[:, 0].mean(dim=1)


def test_guidance_lowers_the_predicted_gap_at_the_same_seed():
    from rgg_ros.bundle import shipped_bundles

    if "maze2d-umaze" not in shipped_bundles():
        pytest.skip("needs the shipped maze2d-umaze bundle (a trained denoiser)")
    base = load_planner("maze2d-umaze", SamplerConfig("ddim", 8))
    predictor = LeftwardGap()
    plain = planner_from(base, PlannerConfig(method="diffuser", sampler=base.sampler), predictor)
    guided = planner_from(base, PlannerConfig(method="rgg", sampler=base.sampler, guidance=GuidanceConfig(alpha=5.0)),
                          predictor)
    starts, goals = np.repeat(START[None], 4, 0), np.repeat(GOAL[None], 4, 0)
    gaps_a = np.array([p.predicted_gap for p in plain.plan_batch(starts, goals, seed=3)])
    b = guided.plan_batch(starts, goals, seed=3)
    gaps_b = np.array([p.predicted_gap for p in b])
    assert np.all(gaps_b < gaps_a)
    for p in b:  # guidance never breaks the inpainted start and goal
        np.testing.assert_allclose(p.states[0], START, atol=1e-5)
        np.testing.assert_allclose(p.states[-1, :2], GOAL, atol=1e-5)


def test_rgg_returns_the_lowest_predicted_gap_of_its_candidates(base):
    guided = _planner(base, "rgg", alpha=1.0)
    plan = guided.plan(START, GOAL, seed=0, n_samples=5, keep_candidates=True)
    x = torch.from_numpy(guided.normalizer.normalize(plan.candidates.astype(np.float32)))
    gaps = guided.gap_predictor(x, torch.zeros(5, dtype=torch.long)).detach().numpy()
    assert plan.predicted_gap == pytest.approx(gaps.min(), abs=1e-4)
    assert plan.attribution.shape == (guided.config.knots - 1,)


def test_rgg_plus_changes_the_plan_and_lambda_zero_is_rgg(base):
    # the tiny model's mid part ends at one knot, where the official Grad-CAM map is flat (TV 0);
    # Selvaraju's reads the block before that down-sampling
    rgg = _planner(base, "rgg", alpha=5.0).plan(START, GOAL, seed=1)
    plus = _planner(base, "rgg+", alpha=5.0, lambda_=50.0, attribution="gradcam_relu").plan(START, GOAL, seed=1)
    assert not np.allclose(rgg.states, plus.states)
    with pytest.raises(ValueError, match="lambda > 0"):
        _planner(base, "rgg+", lambda_=0.0)


def test_guide_objective_is_minus_beta_gap_without_lambda(base):
    predictor = GapPredictor(base.diffusion.model)
    guide = RGGGuide(predictor, GuidanceConfig(beta=2.0))
    x = torch.randn(2, base.config.knots, 4)
    t = torch.full((2,), 3)
    values, grad = guide.gradients(x, {}, t)
    torch.testing.assert_close(values, -2.0 * predictor(x, t).detach())
    assert grad.shape == x.shape and torch.count_nonzero(grad) > 0


def test_tv_over_free_knots_leaves_the_inpainted_knots_out(base):
    from rgg_ros.guidance.attribution import attribution_map, attribution_tv

    predictor = GapPredictor(base.diffusion.model)
    x = torch.randn(2, base.config.knots, 4)
    t = torch.full((2,), 3)
    cond = {0: x[:, 0].clone(), base.config.knots - 1: x[:, -1].clone()}
    values = {}
    for knots in ("all", "free"):
        guide = RGGGuide(predictor, GuidanceConfig(beta=1.0, tv_knots=knots), lambda_=2.0)
        values[knots], _ = guide.gradients(x, cond, t)
    m, gap = attribution_map(predictor, x.clone().requires_grad_(True), t, "gradcam")
    torch.testing.assert_close(values["all"], (-gap - 2.0 * attribution_tv(m)).detach())
    torch.testing.assert_close(values["free"], (-gap - 2.0 * attribution_tv(m[:, 1:-1])).detach())
    with pytest.raises(ValueError, match="tv_knots"):
        GuidanceConfig(tv_knots="ends")


class LinearValue(torch.nn.Module):
    """A stand-in J(tau, t): a fixed linear function of the plan."""

    def __init__(self, like):
        super().__init__()
        self.w = torch.randn_like(like[0])

    def forward(self, x, t):
        return (x * self.w).sum(dim=(1, 2))


class SmoothGap(torch.nn.Module):
    """A stand-in gap predictor with curvature: G = sum mish(tau W1) w2, smooth like a trained one
    (a random-weight U-Net is far rougher than a trained one at the finite difference's step)."""

    def __init__(self, channels, hidden=6):
        super().__init__()
        self.w1 = torch.nn.Parameter(torch.randn(channels, hidden))
        self.w2 = torch.nn.Parameter(torch.randn(hidden))

    def forward(self, x, t):
        return (torch.nn.functional.mish(x @ self.w1) @ self.w2).sum(dim=1)


@pytest.mark.parametrize("knots", ["all", "free"])
def test_finite_difference_rgg_plus_gives_the_exact_objective_and_gradient(base, knots):
    torch.manual_seed(1)
    predictor = SmoothGap(4)
    x = torch.randn(3, base.config.knots, 4)
    t = torch.full((3,), 3)
    cond = {0: x[:, 0].clone()}
    value = LinearValue(x)
    out = {}
    for mode in ("exact", "finite_difference", "forward_difference"):
        cfg = GuidanceConfig(beta=1.5, attribution="saliency", tv_mode=mode, tv_knots=knots)
        out[mode] = RGGGuide(predictor, cfg, lambda_=2.0, value_function=value).gradients(x, cond, t)
    torch.testing.assert_close(out["finite_difference"][0], out["exact"][0])
    torch.testing.assert_close(out["forward_difference"][0], out["exact"][0])
    exact = out["exact"][1]
    torch.testing.assert_close(out["finite_difference"][1], exact, rtol=1e-3, atol=1e-3 * exact.abs().max().item())
    assert ((out["forward_difference"][1] - exact).norm() / exact.norm()).item() < 1e-2


@pytest.mark.parametrize("mode", ["finite_difference", "forward_difference"])
def test_finite_difference_tv_is_refused_for_maps_that_are_not_saliency(mode):
    with pytest.raises(ValueError, match=f"tv_mode '{mode}' needs attribution 'saliency'"):
        GuidanceConfig(attribution="gradcam", tv_mode=mode)


def test_denoised_guidance_reads_g_at_the_x0_estimate_and_differentiates_through_it(base):
    predictor = GapPredictor(base.diffusion.model)
    x = torch.randn(2, base.config.knots, 4)
    t = torch.full((2,), 3)
    cond = {0: x[:, 0].clone(), base.config.knots - 1: x[:, -1].clone()}
    guide = RGGGuide(predictor, GuidanceConfig(beta=1.0, grad_at="denoised"), diffusion=base.diffusion)
    values, grad = guide.gradients(x, cond, t)
    with torch.no_grad():
        x0 = base.diffusion.apply_conditioning(base.diffusion.predict_start(x, t), cond)
        torch.testing.assert_close(values, -predictor(x0, torch.zeros_like(t)))
    _, noisy_grad = RGGGuide(predictor, GuidanceConfig(beta=1.0)).gradients(x, cond, t)
    assert grad.shape == x.shape and torch.count_nonzero(grad) > 0 and not torch.allclose(grad, noisy_grad)
    with pytest.raises(ValueError, match="needs the diffusion model"):
        RGGGuide(predictor, GuidanceConfig(grad_at="denoised"))
    with pytest.raises(ValueError, match="RGG only"):
        RGGGuide(predictor, GuidanceConfig(grad_at="denoised"), 3.0, base.diffusion)
    with pytest.raises(ValueError, match="unknown grad_at"):
        GuidanceConfig(grad_at="clean")


def _cosine(a, b):
    return torch.nn.functional.cosine_similarity(a.flatten(), b.flatten(), dim=0).item()


@pytest.mark.parametrize("attribution", ["gradcam", "gradcam_relu", "saliency", "deeplift", "deeplift_captum"])
@pytest.mark.parametrize("tv_mode", ["first_order", "exact", "finite_difference", "forward_difference"])
def test_rgg_plus_with_a_vanishing_lambda_steers_by_the_true_gap_gradient(base, attribution, tv_mode):
    """As lambda -> 0 the RGG+ guide gradient is -beta grad G of the plain predictor, whatever rule
    the attribution's backward pass uses (DeepLIFT's rescale rule must not leak into grad G)."""
    if tv_mode in ("finite_difference", "forward_difference") and attribution != "saliency":
        pytest.skip("finite-difference TV is for saliency maps only")
    torch.manual_seed(2)
    predictor = GapPredictor(base.diffusion.model).eval()
    for p in predictor.parameters():      # a trained-like head: random weights, not zeros
        torch.nn.init.normal_(p, std=0.3) if p.dim() > 1 else None
    x = torch.randn(3, base.config.knots, 4)
    t = torch.full((3,), 5)
    cfg = GuidanceConfig(beta=2.0, attribution=attribution, tv_mode=tv_mode)
    _, grad = RGGGuide(predictor, cfg, lambda_=1e-9).gradients(x, {}, t)
    xg = x.clone().requires_grad_(True)
    (true,) = torch.autograd.grad(predictor(xg, t).sum(), xg)
    assert _cosine(grad, -2.0 * true) >= 0.9999
    torch.testing.assert_close(grad, -2.0 * true, rtol=1e-4, atol=1e-6 * true.abs().max().item())


def test_official_gradcam_of_a_mid_part_one_knot_long_is_flat(base):
    """What the official code's Grad-CAM gives on a plan its mid part reduces to one knot (Hopper's
    H 32 with four levels does): a constant map, TV 0, so RGG+ with it steers as RGG."""
    from rgg_ros.guidance.attribution import attribution_map, attribution_tv

    predictor = GapPredictor(base.diffusion.model).eval()
    x = torch.randn(2, base.config.knots, 4, requires_grad=True)
    m, _ = attribution_map(predictor, x, torch.full((2,), 3), "gradcam")
    assert predictor.last_mid_output.shape[-1] == 1
    assert torch.all(attribution_tv(m) == 0)


def test_rgg_plus_keeps_the_lowest_gap_plus_lambda_tv_and_the_named_option_leaves_tv_out(base):
    from rgg_ros.guidance.attribution import attribution_map, attribution_tv

    official = _planner(base, "rgg+", alpha=1.0, lambda_=50.0, attribution="gradcam_relu")
    plan = official.plan(START, GOAL, seed=0, n_samples=6, keep_candidates=True)
    x = torch.from_numpy(official.normalizer.normalize(plan.candidates.astype(np.float32)))
    t0 = torch.zeros(6, dtype=torch.long)
    m, g = attribution_map(official.gap_predictor, x.clone().requires_grad_(True), t0, "gradcam_relu")
    objective = (g + 50.0 * attribution_tv(m)).detach().numpy()   # beta 1: G + lambda TV
    kept = int(np.argmin(np.abs(plan.candidates - plan.states[None]).sum((1, 2))))
    assert kept == int(np.argmin(objective))
    gap_only = _planner(base, "rgg+", alpha=1.0, lambda_=50.0, attribution="gradcam_relu", pick="gap_and_value")
    other = gap_only.plan(START, GOAL, seed=0, n_samples=6, keep_candidates=True)
    np.testing.assert_allclose(other.candidates, plan.candidates)          # the same guided candidates
    kept_other = int(np.argmin(np.abs(other.candidates - other.states[None]).sum((1, 2))))
    assert kept_other == int(np.argmin(g.detach().numpy()))
    assert np.argmin(objective) != np.argmin(g.detach().numpy()), "pick a seed where the two rules differ"
