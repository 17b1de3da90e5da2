import json

import numpy as np
import pytest

from rgg_ros.behaviour.sac_training import SacRunConfig, publish_run, read_progress, train_policy
from sim_bridge.controllers.mlp_policy import MlpPolicy
from sim_bridge.data.locomotion_datasets import load_locomotion_dataset


def tiny(**kw):
    base = dict(env="hopper", total_steps=240, hidden_sizes=(32, 32), batch_size=32, learning_starts=50,
                eval_every=120, eval_episodes=2, replay_capacity=1000)
    return SacRunConfig(**{**base, **kw})


def test_tiny_run_checkpoints_publishes_and_resumes(tmp_path):
    run, policies = tmp_path / "run", tmp_path / "policies"
    progress = train_policy(tiny(), run, policies, progress_bar=False, log=lambda *_: None)
    assert progress.steps == 240 and [p["step"] for p in progress.curve] == [120, 240]
    results = json.loads((policies / "hopper-medium" / "results.json").read_text())
    assert results["selected_step"] in (120, 240) and len(results["assessment"]["returns"]) == 10
    assert [p["step"] for p in results["learning_curve"]] == [120, 240]
    replay, meta = load_locomotion_dataset(policies / "hopper-medium" / "replay.npz")
    assert len(replay["observations"]) == results["selected_step"]

    # the exported actor is SB3's deterministic policy, evaluated without torch
    from stable_baselines3 import SAC
    model = SAC.load(run / "sac.zip", device="cpu")
    obs = np.random.default_rng(0).normal(size=(4, 11)).astype(np.float32)
    exported = MlpPolicy.load(run / "checkpoints" / "step_0000240")
    np.testing.assert_allclose(exported.act(obs), model.predict(obs, deterministic=True)[0], atol=1e-5)

    resumed = train_policy(tiny(total_steps=360), run, None, progress_bar=False, log=lambda *_: None)
    assert resumed.steps == 360 and resumed.resumes == 1 and len(resumed.curve) == 3
    assert read_progress(run).steps == 360
    assert set(publish_run(run, policies, tiny(total_steps=360))) == {"medium", "best"}


def test_a_run_with_other_settings_is_refused(tmp_path):
    train_policy(tiny(total_steps=120), tmp_path, None, progress_bar=False, log=lambda *_: None)
    with pytest.raises(ValueError, match="other settings \\(seed\\)"):
        train_policy(tiny(total_steps=240, seed=1), tmp_path, None, progress_bar=False, log=lambda *_: None)


def test_bad_configs_are_refused_by_name():
    with pytest.raises(ValueError, match="unknown locomotion env 'ant'"):
        tiny(env="ant")
    with pytest.raises(ValueError, match="total_steps must be an integer >= 1"):
        tiny(total_steps=0)
    with pytest.raises(ValueError, match="exceeds replay_capacity"):
        tiny(total_steps=2000)
    with pytest.raises(ValueError, match="learning_rate must be finite"):
        tiny(learning_rate=float("nan"))
    with pytest.raises(ValueError, match="time_budget_min"):
        train_policy(tiny(), "unused", None, time_budget_min=-1)
    assert tiny().target_return == pytest.approx(3234.3 / 3)
