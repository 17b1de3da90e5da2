"""Fixtures of the training tests: a Trainer over a tiny diffusion model and random windows."""
import pytest


@pytest.fixture
def tiny_trainer(make_tiny_config):
    """``tiny_trainer(run_dir, steps=30, **trainer_kwargs)``: a fresh Trainer (same seeds each call),
    whose loss checks that batch, noise and model share a device."""
    import torch

    from rgg_ros.diffuser_model import build_diffusion, inpainting_conditions
    from rgg_ros.training.trainer import Trainer, TrainConfig

    def make(run_dir, steps=30, **kwargs):
        cfg = make_tiny_config()
        torch.manual_seed(0)
        model = build_diffusion(cfg)
        data = torch.rand(64, cfg.knots, 4) * 2 - 1

        def sample(b, rng):
            return data[rng.integers(0, len(data), b)]

        def loss(m, x, g):
            assert x.device == g.device == next(m.parameters()).device   # batch, noise and model together
            return m.loss(x, inpainting_conditions(x), generator=g)[0]

        tc = TrainConfig(steps=steps, batch_size=8, checkpoint_every=7, ema_start=10, ema_every=2, seed=3)
        return Trainer(model, loss, sample, tc, run_dir, desc="test", **kwargs)
    return make
