import math

import pytest
import torch

from rgg_ros.diffusion import NoiseSchedule, cosine_beta_schedule


def test_cosine_betas_are_increasing_inside_unit_interval():
    betas = cosine_beta_schedule(64)
    assert betas.dtype == torch.float32 and betas.shape == (64,)
    assert (betas > 0).all() and (betas < 1).all()
    assert (betas[1:] >= betas[:-1]).all()
    assert betas.max() <= 0.999


def test_alphas_cumprod_decrease_from_near_one():
    s = NoiseSchedule(cosine_beta_schedule(32))
    ac = s.alphas_cumprod
    assert (ac[1:] < ac[:-1]).all()
    assert 0.99 < ac[0] < 1.0 and 0.0 <= ac[-1] < 0.01
    assert torch.allclose(s.alphas_cumprod_prev[1:], ac[:-1])
    assert s.alphas_cumprod_prev[0] == 1.0


def test_q_posterior_matches_hand_computation():
    s = NoiseSchedule(cosine_beta_schedule(10))
    b = [float(v) for v in s.betas]
    step = 3
    abar_t = math.prod(1 - v for v in b[:step + 1])
    abar_prev = math.prod(1 - v for v in b[:step])
    coef_x0 = b[step] * math.sqrt(abar_prev) / (1 - abar_t)
    coef_xt = (1 - abar_prev) * math.sqrt(1 - b[step]) / (1 - abar_t)
    var = b[step] * (1 - abar_prev) / (1 - abar_t)

    x0, xt = torch.full((1, 2, 3), 0.7), torch.full((1, 2, 3), -0.4)
    mean, variance, log_variance = s.q_posterior(x0, xt, torch.tensor([step]))
    assert mean.shape == (1, 2, 3) and variance.shape == (1, 1, 1)
    assert mean[0, 0, 0].item() == pytest.approx(coef_x0 * 0.7 - coef_xt * 0.4, rel=1e-5)
    assert variance.item() == pytest.approx(var, rel=1e-5)
    assert log_variance.item() == pytest.approx(math.log(var), rel=1e-5)


def test_noise_and_start_predictions_invert_q_sample():
    s = NoiseSchedule(cosine_beta_schedule(16))
    g = torch.Generator().manual_seed(0)
    x0 = torch.rand(4, 8, 3, generator=g) * 2 - 1
    noise = torch.randn(4, 8, 3, generator=g)
    t = torch.tensor([0, 3, 9, 15])
    xt = s.q_sample(x0, t, noise)
    assert not torch.allclose(xt, x0)
    assert torch.allclose(s.predict_start_from_noise(xt, t, noise), x0, atol=1e-4)
    assert torch.allclose(s.predict_noise_from_start(xt, t, x0), noise, atol=1e-3)


def test_sigma_is_the_ve_noise_scale():
    s = NoiseSchedule(cosine_beta_schedule(20))
    abar = float(s.alphas_cumprod[18])
    assert s.sigma(18) == pytest.approx(math.sqrt(1 - abar) / math.sqrt(abar), rel=1e-5)
    sig = s.sigma(torch.arange(20))
    assert (sig[1:] > sig[:-1]).all()


def test_schedule_buffers_are_not_saved_with_weights():
    assert NoiseSchedule(cosine_beta_schedule(8)).state_dict() == {}
