"""The restoration gap's equations, on a tiny random model and on a model whose answer is known."""
import json
import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from torch import nn

from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig, GaussianDiffusion
from rgg_ros.diffusion.normalizers import LimitsNormalizer
from rgg_ros.guidance.restoration_gap import (
    GapConfig, chi_tail_radius, estimate_score_bound, free_knots, perturb, plan_distances, proposition1,
    proposition1_dimension, reduce_samples, restoration_gap, restore_samples, restore_timesteps,
    score_norms, t_hat_step, threshold_errors,
)

K, D = 8, 4  # knots and observation dims of the tiny config (horizon 32, stride 4)
PAPER = GapConfig(dims="all", distance="whole")  # the paper's reading: every dim, the whole plan


class ConstantX0(nn.Module):
    """A denoiser that always predicts the same clean plan mu: the data is a point mass at mu."""

    def __init__(self, mu: torch.Tensor):
        super().__init__()
        self.register_buffer("mu", mu)

    def forward(self, x, t):
        return self.mu.expand_as(x).clone()


@pytest.fixture(scope="module")
def tiny(make_tiny_config):
    torch.manual_seed(0)
    return build_diffusion(make_tiny_config()).eval()


@pytest.fixture(scope="module")
def point_mass():
    mu = torch.linspace(-0.5, 0.5, K * D).reshape(1, K, D)
    diffusion = GaussianDiffusion(ConstantX0(mu), K, D, 0, DiffusionConfig(n_timesteps=16, clip_denoised=False))
    return diffusion.eval(), mu


def plans(n=3, seed=0):
    g = torch.Generator().manual_seed(seed)
    x0 = torch.rand((n, K, D), generator=g) * 1.6 - 0.8
    return x0, {0: x0[:, 0].clone(), K - 1: x0[:, -1].clone()}


def gen(seed=0):
    return torch.Generator().manual_seed(seed)


# ------------------------------------------------------------------------------ config
def test_config_round_trips_through_json_and_rejects_unknown_options():
    cfg = GapConfig(t_hat=0.7, dims="positions", distance="worst_transition", reduction="min_sq")
    assert GapConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    for bad in ({"reduction": "median"}, {"dims": "velocities"}, {"units": "cm"}, {"t_hat": 0.0},
                {"sampler": "ddpm", "n_steps": 8}, {"n_samples": 0}):
        with pytest.raises(ValueError):
            GapConfig(**bad)
    with pytest.raises(ValueError, match="unknown"):
        GapConfig.from_dict({"t_hat": 0.9, "samples": 3})


def test_t_hat_maps_to_a_step_and_each_sampler_walks_down_to_zero(tiny):
    assert t_hat_step(64, 0.9) == 57 and t_hat_step(8, 0.9) == 6 and t_hat_step(64, 1.0) == 63
    assert restore_timesteps(tiny, 6, GapConfig(sampler="ddpm", n_steps=None)) == [6, 5, 4, 3, 2, 1, 0]
    steps = restore_timesteps(tiny, 6, GapConfig(sampler="ddim", n_steps=3))
    assert steps[0] == 6 and steps[-1] == 0 and len(steps) == 3
    # more ddim steps than there are from t_hat: every step, never an error
    assert restore_timesteps(tiny, 2, GapConfig(sampler="ddim", n_steps=8)) == [2, 1, 0]


# ------------------------------------------------------------------------------ perturb / restore
def test_perturb_is_the_ve_perturbation_scaled_by_alpha(tiny):
    x0, _ = plans()
    noise = torch.randn(x0.shape, generator=gen(1))
    step = 5
    alpha = math.sqrt(tiny.schedule.alpha_bar(step))
    expected = alpha * (x0 + tiny.schedule.sigma(step) * noise)
    torch.testing.assert_close(perturb(tiny, x0, step, noise), expected, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("cfg", [GapConfig(sampler="ddpm", n_steps=None, n_samples=4),
                                 GapConfig(sampler="ddim", n_steps=3, n_samples=4)])
def test_restored_plans_have_the_plan_shape_and_keep_start_and_goal_exactly(tiny, cfg):
    x0, cond = plans(3)
    restored = restore_samples(tiny, x0, cond, cfg, gen())
    assert restored.shape == (3, 4, K, D)
    for s in range(4):
        assert torch.equal(restored[:, s, 0], cond[0]) and torch.equal(restored[:, s, K - 1], cond[K - 1])
    assert not torch.allclose(restored[:, :, 1:-1], x0[:, None, 1:-1])  # the free knots did move
    gaps = restoration_gap(tiny, x0, cond, cfg, gen())
    assert gaps.shape == (3,) and torch.all(gaps > 0)


def test_the_same_seed_gives_the_same_gap_and_another_seed_another(tiny):
    x0, cond = plans(4)
    cfg = GapConfig(sampler="ddpm", n_steps=None, n_samples=3)
    a, b = restoration_gap(tiny, x0, cond, cfg, gen(7)), restoration_gap(tiny, x0, cond, cfg, gen(7))
    assert torch.equal(a, b)
    assert not torch.allclose(a, restoration_gap(tiny, x0, cond, cfg, gen(8)))


def test_the_deterministic_restore_does_not_depend_on_the_chunk_size(tiny):
    x0, cond = plans(5)
    big = restoration_gap(tiny, x0, cond, GapConfig(n_samples=3, n_steps=3, chunk_size=1000), gen(2))
    small = restoration_gap(tiny, x0, cond, GapConfig(n_samples=3, n_steps=3, chunk_size=4), gen(2))
    torch.testing.assert_close(small, big, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("cfg", [replace(PAPER, sampler="ddpm", n_steps=None), replace(PAPER, n_steps=4)])
def test_a_point_mass_model_restores_every_plan_to_its_point(point_mass, cfg):
    # whatever the noise, the restored free knots are mu: the gap is ||x0 - mu|| over the free
    # knots, the same for every sample, so the mean of L2 and the min of squares agree exactly
    diffusion, mu = point_mass
    x0, cond = plans(3)
    expected = (x0 - mu)[:, 1:-1].pow(2).sum((-1, -2)).sqrt()
    torch.testing.assert_close(restoration_gap(diffusion, x0, cond, cfg, gen()), expected, rtol=1e-4, atol=1e-5)
    min_sq = replace(cfg, reduction="min_sq")
    torch.testing.assert_close(restoration_gap(diffusion, x0, cond, min_sq, gen()), expected ** 2, rtol=1e-4, atol=1e-5)


# ------------------------------------------------------------------------------ distances
def test_whole_plan_and_worst_transition_distances_by_hand():
    x0 = torch.zeros(1, 6, 4)
    restored = torch.zeros(1, 3, 6, 4)
    restored[0, 0, 3, 0] = 2.0                      # one knot off by 2
    restored[0, 1, 3, 1] = restored[0, 1, 4, 1] = 1.0  # two neighbouring knots off by 1
    restored[0, 2, 1, 0] = restored[0, 2, 5, 0] = 1.0  # two distant knots off by 1
    whole = plan_distances(x0, restored, PAPER)
    worst = plan_distances(x0, restored, replace(PAPER, distance="worst_transition"))
    torch.testing.assert_close(whole, torch.tensor([[2.0, math.sqrt(2), math.sqrt(2)]]))
    torch.testing.assert_close(worst, torch.tensor([[2.0, math.sqrt(2), 1.0]]))
    step = plan_distances(x0, restored, replace(PAPER, distance="worst_step"))
    torch.testing.assert_close(step, torch.tensor([[2.0, 1.0, 1.0]]))


def test_worst_step_ignores_a_rigid_shift_and_median_reduction():
    x0 = torch.zeros(1, 5, 4)
    shifted = torch.full((1, 1, 5, 4), 0.7)  # the same path moved: no displacement differs
    assert plan_distances(x0, shifted, replace(PAPER, distance="worst_step")).item() == pytest.approx(0.0)
    assert plan_distances(x0, shifted, replace(PAPER, distance="worst_transition")).item() > 0.0
    d = torch.tensor([[0.1, 5.0, 0.3]])
    assert reduce_samples(d, "median_l2").item() == pytest.approx(0.3)
    assert reduce_samples(d, "mean_l2").item() == pytest.approx(5.4 / 3)


def test_positions_only_and_world_units():
    x0 = torch.zeros(1, 3, 4)
    restored = torch.zeros(1, 1, 3, 4)
    restored[0, 0, 1] = torch.tensor([0.3, 0.4, 1.0, 1.0])  # positions off by 0.5, velocities by sqrt(2)
    assert plan_distances(x0, restored, replace(PAPER, dims="positions")).item() == pytest.approx(0.5)
    assert plan_distances(x0, restored, PAPER).item() == pytest.approx(math.sqrt(0.25 + 2.0))
    # world units: [-1, 1] spans 10 world units in x, y (half range 5) and 2 in velocity (half range 1)
    norm = LimitsNormalizer(mins=[-5, -5, -1, -1], maxs=[5, 5, 1, 1])
    world = replace(PAPER, units="world", dims="positions")
    assert plan_distances(x0, restored, world, normalizer=norm).item() == pytest.approx(2.5)
    with pytest.raises(ValueError, match="normalizer"):
        plan_distances(x0, restored, world)


def test_actions_are_left_out_of_the_distance():
    x0 = torch.zeros(1, 3, 6)  # 2 action dims first, then 4 observation dims
    restored = torch.zeros(1, 1, 3, 6)
    restored[0, 0, 1, :2] = 10.0
    restored[0, 0, 1, 2] = 0.5
    assert plan_distances(x0, restored, PAPER, action_dim=2).item() == pytest.approx(0.5)


def test_reductions_over_samples_by_hand():
    d = torch.tensor([[1.0, 2.0], [3.0, 0.5]])
    torch.testing.assert_close(reduce_samples(d, "mean_l2"), torch.tensor([1.5, 1.75]))
    torch.testing.assert_close(reduce_samples(d, "min_sq"), torch.tensor([1.0, 0.25]))


# ------------------------------------------------------------------------------ Proposition 1
def test_proposition1_against_hand_computed_values():
    # d = 4, delta = e^-1 (log delta = -1): r = sqrt(4 + 2 sqrt(4) + 2) = sqrt(10) = 3.16227766
    #   sigma = 2, C = 1: b = 2 (1 * 2 + sqrt(4) + sqrt(10)) = 2 (4 + 3.16227766) = 14.32455532
    #   min Delta = (2 sqrt(4) + 2 sqrt(10)) / 2 = 2 + sqrt(10) = 5.16227766
    b, min_delta = proposition1(4, 2.0, 1.0, math.exp(-1))
    assert b == pytest.approx(14.32455532) and min_delta == pytest.approx(5.16227766)
    # d = 1, delta = e^-4: r = sqrt(1 + 2 sqrt(4) + 8) = sqrt(13) = 3.60555128
    #   sigma = 0.5, C = 2: b = 0.5 (2 * 0.5 + 1 + sqrt(13)) = 0.5 * 5.60555128 = 2.80277564
    #   min Delta = (2 + 2 sqrt(13)) / 0.5 = 4 + 4 sqrt(13) = 18.42220510
    b, min_delta = proposition1(1, 0.5, 2.0, math.exp(-4))
    assert b == pytest.approx(2.80277564) and min_delta == pytest.approx(18.42220510)
    for bad in ((0, 1.0, 1.0, 0.1), (4, 0.0, 1.0, 0.1), (4, 1.0, -1.0, 0.1), (4, 1.0, 1.0, 1.0)):
        with pytest.raises(ValueError):
            proposition1(*bad)


def test_the_chi_tail_radius_bounds_the_noise_norm_with_probability_delta():
    d, delta = 10, 0.05
    norms = torch.randn((20_000, d), generator=gen(0)).norm(dim=1)
    assert float((norms >= chi_tail_radius(d, delta)).double().mean()) <= delta


def test_proposition1_dimension_counts_free_knots_and_used_dims():
    cond = {0: torch.zeros(1, 4), 7: torch.zeros(1, 4)}
    assert free_knots(8, cond).tolist() == [False] + [True] * 6 + [False]
    assert proposition1_dimension(8, cond, PAPER, 4) == 24
    assert proposition1_dimension(8, cond, replace(PAPER, dims="positions"), 4) == 12


@pytest.mark.parametrize("at", ["clean", "perturbed"])
def test_score_norms_match_the_point_mass_score(point_mass, at):
    # data = a point mass at mu: the VE-perturbed density is N(mu, sigma^2 I), whose score at
    # tau~ is -(tau~ - mu) / sigma^2; at the clean plan tau~ = tau
    diffusion, mu = point_mass
    x0, cond = plans(3)
    cfg = replace(PAPER, t_hat=0.5)
    step = t_hat_step(diffusion.n_timesteps, cfg.t_hat)
    sigma = diffusion.schedule.sigma(step)
    if at == "clean":
        tau = x0
    else:
        noise = torch.randn(x0.shape, generator=gen(3))
        tau = x0 + sigma * noise
    expected = ((tau - mu) / sigma ** 2)[:, 1:-1].pow(2).sum((-1, -2)).sqrt()
    got = score_norms(diffusion, x0, cond, cfg, at=at, generator=gen(3))
    torch.testing.assert_close(got, expected, rtol=1e-3, atol=1e-5)


def test_C_is_the_max_or_a_quantile_of_the_norms():
    norms = torch.arange(1.0, 101.0)
    assert estimate_score_bound(norms) == 100.0
    assert estimate_score_bound(norms, 0.5) == pytest.approx(50.5)
    with pytest.raises(ValueError):
        estimate_score_bound(torch.empty(0))


def test_empirical_errors_of_the_threshold_test():
    gaps = np.array([0.1, 0.5, 2.0, 3.0, 0.2])
    artifact = np.array([False, False, False, True, True])
    e = threshold_errors(gaps, artifact, b=1.0)
    # normal: 2.0 > 1 flagged -> type I 1/3; artifacts: 0.2 <= 1 missed -> type II 1/2
    assert e["type_I"] == pytest.approx(1 / 3) and e["type_II"] == pytest.approx(0.5)
    assert e["n_normal"] == 3 and e["n_artifact"] == 2


def test_batch_restoration_gap_reads_each_plan_against_the_others():
    from rgg_ros.guidance.restoration_gap import GapConfig, batch_restoration_gap

    x = torch.zeros(3, 5, 4)
    x[2, 2, :2] = torch.tensor([3.0, 4.0])   # one plan jumps off at knot 2 (distance 5 there)
    gaps = batch_restoration_gap(x, GapConfig())
    # worst transition over positions: knots (1, 2) or (2, 3) hold the jump, sqrt(0 + 25) = 5
    torch.testing.assert_close(gaps, torch.tensor([2.5, 2.5, 5.0]))   # mean over the two others
    with pytest.raises(ValueError, match="B >= 2"):
        batch_restoration_gap(x[:1])
