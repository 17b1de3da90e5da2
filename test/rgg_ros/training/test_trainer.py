import torch

from rgg_ros.diffuser_model import build_diffusion, inpainting_conditions
from rgg_ros.training.trainer import Trainer, TrainConfig


def _trainer(make_cfg, run_dir, steps=30):
    cfg = make_cfg()
    torch.manual_seed(0)
    model = build_diffusion(cfg)
    data = torch.rand(64, cfg.knots, 4) * 2 - 1

    def sample(b, rng):
        return data[rng.integers(0, len(data), b)]

    def loss(m, x, g):
        return m.loss(x, inpainting_conditions(x), generator=g)[0]

    tc = TrainConfig(steps=steps, batch_size=8, checkpoint_every=7, ema_start=10, ema_every=2, seed=3)
    return Trainer(model, loss, sample, tc, run_dir, desc="test")


def test_resume_gives_the_same_weights_as_an_uninterrupted_run(make_tiny_config, tmp_path):
    whole = _trainer(make_tiny_config, tmp_path / "whole")
    whole.train(progress=False)
    first = _trainer(make_tiny_config, tmp_path / "split")
    first.train(stop_at=13, progress=False)         # "killed" after step 13 (checkpointed there)
    assert first.step == 13
    second = _trainer(make_tiny_config, tmp_path / "split")            # a fresh process resumes from the file
    result = second.train(resume=True, progress=False)
    assert result.finished and second.step == 30
    for a, b in zip(whole.model.state_dict().values(), second.model.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    for a, b in zip(whole.ema.state_dict().values(), second.ema.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert not list((tmp_path / "split").glob("*.tmp"))


def test_resume_with_other_settings_is_refused(make_tiny_config, tmp_path):
    t = _trainer(make_tiny_config, tmp_path, steps=10)
    t.train(progress=False)
    other = _trainer(make_tiny_config, tmp_path, steps=20)
    other.cfg.learning_rate = 1e-3
    try:
        other.train(resume=True, progress=False)
    except ValueError as e:
        assert "same settings" in str(e)
    else:
        raise AssertionError("resume with a different config was accepted")
