import json
import math
from dataclasses import asdict

import pytest
import torch
from torch import nn

from rgg_ros.diffusion import (DiffusionConfig, GaussianDiffusion, TemporalUNet, UNetConfig,
                               ddim_step, ddim_timesteps, ddpm_step)

H, OBS, T = 16, 2, 16


def make_diffusion(action_dim=0, seed=0, **cfg):
    torch.manual_seed(seed)
    net = TemporalUNet(OBS + action_dim, H, UNetConfig(dim=8, dim_mults=(1, 2)))
    return GaussianDiffusion(net, H, OBS, action_dim, DiffusionConfig(n_timesteps=T, **cfg))


def start_goal(batch=3, seed=1):
    g = torch.Generator().manual_seed(seed)
    # a start outside [-1, 1] too: conditions must survive the clipping of x0 exactly
    start = torch.randn(batch, OBS, generator=g) * 2
    goal = torch.rand(batch, OBS, generator=g)
    return {0: start, H - 1: goal}


class RecordingModel(nn.Module):
    """Stands in for the U-Net: predicts x0 = shrink * x_t and records the steps it was asked at."""

    def __init__(self, transition_dim, shrink=0.5):
        super().__init__()
        self.transition_dim, self.horizon, self.shrink = transition_dim, H, shrink
        self.steps = []

    def forward(self, x, t):
        self.steps.append(int(t[0]))
        return self.shrink * x


class ConstantModel(nn.Module):
    """An oracle denoiser that always predicts the same clean plan."""

    def __init__(self, plan):
        super().__init__()
        self.register_buffer("plan", plan)

    def forward(self, x, t):
        return self.plan.expand_as(x)


class PullTowardOne:
    """Guide with value -||x - 1||^2: its gradient points every entry toward +1."""

    def __init__(self, t_stopgrad=0, scale=1.0, n_guide_steps=2):
        self.t_stopgrad, self.scale, self.n_guide_steps = t_stopgrad, scale, n_guide_steps
        self.calls = 0

    def gradients(self, x, cond, t):
        self.calls += 1
        x = x.requires_grad_()
        value = -((x - 1) ** 2).sum(dim=(1, 2))
        (grad,) = torch.autograd.grad(value.sum(), x)  # fails if the sampler left grad disabled
        return value, grad


def test_config_json_round_trip():
    cfg = DiffusionConfig(n_timesteps=20, predict_epsilon=True, clip_denoised=False)
    assert DiffusionConfig.from_dict(json.loads(json.dumps(asdict(cfg)))) == cfg


def test_apply_conditioning_copies_and_passes_gradients():
    d = make_diffusion(action_dim=2)
    x = torch.zeros(3, H, 4, requires_grad=True)
    cond = start_goal()
    out = d.apply_conditioning(x, cond)
    assert torch.equal(out[:, 0, 2:], cond[0]) and torch.equal(out[:, H - 1, 2:], cond[H - 1])
    assert torch.equal(out[:, 0, :2], torch.zeros(3, 2))  # actions are left alone
    assert (x == 0).all()
    out.sum().backward()
    assert (x.grad[:, 0, 2:] == 0).all() and (x.grad[:, 0, :2] == 1).all()
    assert (x.grad[:, 1:H - 1] == 1).all()


def test_condition_of_wrong_width_is_rejected():
    with pytest.raises(ValueError, match="observation dims"):
        make_diffusion().apply_conditioning(torch.zeros(1, H, OBS), {0: torch.zeros(1, 3)})


def test_loss_weights_follow_diffuser():
    d = make_diffusion(action_dim=2)
    w = d.loss_weights
    assert w.shape == (H, 4)
    assert (w[0, :2] == 10.0).all() and (w[0, 2:] == 1.0).all() and (w[1:] == 1.0).all()
    d = make_diffusion(action_dim=2, loss_discount=0.9)
    w = d.loss_weights
    assert w[1, 0] / w[2, 0] == pytest.approx(1 / 0.9) and w[1:, 3].mean() < 1.0
    assert "loss_weights" not in d.state_dict()


def test_loss_reports_first_action_only_with_actions():
    g = torch.Generator().manual_seed(0)
    _, info = make_diffusion(action_dim=2).loss(torch.rand(2, H, 4), {}, g)
    assert set(info) == {"a0_loss"}
    loss, info = make_diffusion().loss(torch.rand(2, H, OBS), {}, g)
    assert info == {} and loss.item() > 0


def test_loss_falls_when_training_a_tiny_model():
    torch.manual_seed(0)
    d = make_diffusion()
    h = torch.linspace(0, 1, H)
    phase = torch.linspace(0, 1.5, 8)[:, None]
    data = torch.stack([0.8 * torch.cos(3 * h + phase), 0.8 * torch.sin(3 * h + phase)], dim=-1)
    cond = {0: data[:, 0], H - 1: data[:, -1]}

    def eval_loss():
        with torch.no_grad():
            return d.loss(data, cond, torch.Generator().manual_seed(123))[0].item()

    initial = eval_loss()
    opt = torch.optim.Adam(d.parameters(), lr=1e-2)
    g = torch.Generator().manual_seed(1)
    for _ in range(150):
        loss, _ = d.loss(data, cond, g)
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert eval_loss() < 0.7 * initial


@pytest.mark.parametrize("sampler", ["ddpm", "ddim"])
@pytest.mark.parametrize("action_dim", [0, 2])
def test_inpainting_is_exact(sampler, action_dim):
    d = make_diffusion(action_dim=action_dim)
    cond = start_goal()
    x = d.sample(cond, 3, sampler=sampler, n_steps=4 if sampler == "ddim" else None,
                 generator=torch.Generator().manual_seed(0))
    assert x.shape == (3, H, OBS + action_dim)
    assert torch.equal(x[:, 0, action_dim:], cond[0])
    assert torch.equal(x[:, H - 1, action_dim:], cond[H - 1])
    assert x[:, 1:H - 1].abs().max() <= 1.0 + 1e-6  # clipped x0 in between


@pytest.mark.parametrize("sampler,eta", [("ddpm", 0.0), ("ddim", 0.0), ("ddim", 1.0)])
def test_samples_are_seeded(sampler, eta):
    d = make_diffusion()
    cond = start_goal(batch=2)

    def draw(seed):
        return d.sample(cond, 2, sampler=sampler, n_steps=5 if sampler == "ddim" else None,
                        eta=eta, generator=torch.Generator().manual_seed(seed))

    assert torch.equal(draw(7), draw(7))
    assert not torch.allclose(draw(7), draw(8))


def test_ddim_timesteps_are_evenly_spaced_and_include_both_ends():
    assert ddim_timesteps(16, 4) == [15, 10, 5, 0]
    assert ddim_timesteps(16, 16) == list(range(15, -1, -1))
    assert ddim_timesteps(64, 4, t_start=57) == [57, 38, 19, 0]
    assert ddim_timesteps(16, 1) == [15]
    with pytest.raises(ValueError):
        ddim_timesteps(16, 17)
    with pytest.raises(ValueError):
        ddim_timesteps(16, 2, t_start=16)


@pytest.mark.parametrize("sampler,n_steps,expected", [
    ("ddpm", None, list(range(T - 1, -1, -1))),
    ("ddim", T, list(range(T - 1, -1, -1))),
    ("ddim", 4, [15, 10, 5, 0]),
])
def test_sampler_visits_the_planned_steps(sampler, n_steps, expected):
    model = RecordingModel(OBS)
    d = GaussianDiffusion(model, H, OBS, 0, DiffusionConfig(n_timesteps=T))
    d.sample({}, 2, sampler=sampler, n_steps=n_steps, generator=torch.Generator().manual_seed(0))
    assert model.steps == expected


def test_denoise_restores_from_an_intermediate_step():
    model = RecordingModel(OBS)
    d = GaussianDiffusion(model, H, OBS, 0, DiffusionConfig(n_timesteps=T))
    g = torch.Generator().manual_seed(0)
    cond = start_goal(batch=2)
    plan = torch.rand(2, H, OBS, generator=g) * 2 - 1
    t_start = 9
    t = torch.full((2,), t_start)
    noisy = d.schedule.q_sample(plan, t, torch.randn(plan.shape, generator=g))
    out = d.denoise(noisy, cond, list(range(t_start, -1, -1)), generator=g)
    assert model.steps == list(range(t_start, -1, -1))
    assert torch.equal(out[:, 0], cond[0]) and out.shape == plan.shape
    model.steps.clear()
    d.denoise(noisy, cond, d.ddim_timesteps(4, t_start=t_start), sampler="ddim")
    assert model.steps == [9, 6, 3, 0]
    with pytest.raises(ValueError, match="ddpm"):
        d.denoise(noisy, cond, [9, 5, 0])


@pytest.mark.parametrize("sampler", ["ddpm", "ddim"])
def test_oracle_denoiser_returns_its_plan(sampler):
    plan = torch.rand(1, H, OBS, generator=torch.Generator().manual_seed(3)) * 2 - 1
    d = GaussianDiffusion(ConstantModel(plan), H, OBS, 0, DiffusionConfig(n_timesteps=T))
    x = d.sample({}, 2, sampler=sampler, n_steps=3 if sampler == "ddim" else None,
                 generator=torch.Generator().manual_seed(0))
    assert torch.allclose(x, plan.expand(2, -1, -1), atol=1e-5)


def test_epsilon_prediction_goes_through_the_schedule():
    d = GaussianDiffusion(RecordingModel(OBS, shrink=0.0), H, OBS, 0,
                          DiffusionConfig(n_timesteps=T, predict_epsilon=True, clip_denoised=False))
    x, t = torch.full((1, H, OBS), 0.5), torch.tensor([10])
    expected = 0.5 * d.schedule.sqrt_recip_alphas_cumprod[10]
    assert torch.allclose(d.predict_start(x, t), expected.expand_as(x))


def test_ddim_with_eta_one_has_the_ddpm_posterior_variance():
    d = make_diffusion()
    s, step = d.schedule, 7
    z = torch.ones(1)
    sigma = ddim_step(torch.zeros(1), torch.zeros(1), s.alpha_bar(step), s.alpha_bar(step - 1), 1.0, z)
    assert sigma.item() ** 2 == pytest.approx(float(s.posterior_variance[step]), rel=1e-4)


@pytest.mark.parametrize("sampler", ["ddpm", "ddim"])
def test_guide_pulls_samples_and_t_stopgrad_disables_it(sampler):
    d = GaussianDiffusion(RecordingModel(OBS), H, OBS, 0, DiffusionConfig(n_timesteps=T))
    cond = start_goal(batch=2)
    n_steps = 6 if sampler == "ddim" else None

    def draw(guide, **kw):
        return d.sample(cond, 2, sampler=sampler, n_steps=n_steps, guide=guide,
                        generator=torch.Generator().manual_seed(5), **kw)

    plain = draw(None)
    guide = PullTowardOne()
    guided, values = draw(guide, return_values=True)
    assert guide.calls == 2 * (T if sampler == "ddpm" else n_steps)
    assert values.shape == (2,)
    free = slice(1, H - 1)
    assert guided[:, free].mean() > plain[:, free].mean() + 0.05
    stopped = draw(PullTowardOne(t_stopgrad=T))
    assert torch.equal(stopped, plain)


def test_ddpm_step_adds_posterior_std_noise_except_at_zero():
    mean, log_var, z = torch.zeros(2), torch.full((2,), math.log(0.25)), torch.ones(2)
    assert torch.allclose(ddpm_step(mean, log_var, 3, z), torch.full((2,), 0.5))
    assert torch.equal(ddpm_step(mean, log_var, 0, z), mean)
