import json

import numpy as np
import pytest

from sim_bridge.controllers.mlp_policy import MlpPolicy, MlpPolicyConfig, PolicyError, copy_policy, save_policy


def random_policy(folder, env="hopper", obs_dim=11, act_dim=3, hidden=(16, 16), seed=0, source=None):
    cfg = MlpPolicyConfig(env=env, observation_dim=obs_dim, action_dim=act_dim, hidden_sizes=hidden,
                          action_low=(-1.0,) * act_dim, action_high=(1.0,) * act_dim, source=source or {"step": 0})
    rng = np.random.default_rng(seed)
    tensors = {k: rng.normal(0, 0.3, s).astype(np.float32) for k, s in cfg.tensor_shapes().items()}
    return save_policy(folder, cfg, tensors), tensors


def test_round_trip_and_deterministic_mean_action(tmp_path):
    folder, tensors = random_policy(tmp_path / "p")
    policy = MlpPolicy.load(folder)
    obs = np.linspace(-1, 1, 11)
    h = np.maximum(tensors["hidden.0.weight"] @ obs + tensors["hidden.0.bias"], 0)
    h = np.maximum(tensors["hidden.1.weight"] @ h + tensors["hidden.1.bias"], 0)
    np.testing.assert_allclose(policy.act(obs), np.tanh(tensors["mu.weight"] @ h + tensors["mu.bias"]), atol=1e-6)
    np.testing.assert_array_equal(policy.act(obs), policy.act(obs))
    a, b = policy.act(obs, np.random.default_rng(1)), policy.act(obs, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, policy.act(obs)) and np.all(np.abs(a) <= 1)
    assert policy.act(np.zeros((5, 11))).shape == (5, 3)
    assert copy_policy(folder, tmp_path / "q") and MlpPolicy.load(tmp_path / "q").content_sha256 == policy.content_sha256


def test_damaged_or_edited_policies_are_refused(tmp_path):
    folder, _ = random_policy(tmp_path / "p")
    weights = folder / "actor.safetensors"
    blob = bytearray(weights.read_bytes())
    blob[-1] ^= 1
    weights.write_bytes(bytes(blob))
    with pytest.raises(PolicyError, match="sha256 differs"):
        MlpPolicy.load(folder)
    folder, _ = random_policy(tmp_path / "r")
    body = json.loads((folder / "policy.json").read_text())
    body["config"]["env"] = "walker2d"
    (folder / "policy.json").write_text(json.dumps(body))
    with pytest.raises(PolicyError, match="content_sha256"):
        MlpPolicy.load(folder)
    with pytest.raises(PolicyError, match="not a policy folder"):
        MlpPolicy.load(tmp_path / "missing")


def test_bad_configs_and_tensors_are_refused_by_name(tmp_path):
    with pytest.raises(PolicyError, match="'action_dim'"):
        MlpPolicyConfig("hopper", 11, 0, (8,), (), ())
    with pytest.raises(PolicyError, match="'hidden_sizes'"):
        MlpPolicyConfig("hopper", 11, 3, (), (-1.0,) * 3, (1.0,) * 3)
    cfg = MlpPolicyConfig("hopper", 11, 3, (8,), (-1.0,) * 3, (1.0,) * 3)
    tensors = {k: np.zeros(s, np.float32) for k, s in cfg.tensor_shapes().items()}
    tensors["mu.weight"] = np.zeros((3, 9), np.float32)
    with pytest.raises(PolicyError, match="'mu.weight' has shape"):
        save_policy(tmp_path / "p", cfg, tensors)
    tensors["mu.weight"] = np.full((3, 8), np.nan, np.float32)
    with pytest.raises(PolicyError, match="NaN"):
        save_policy(tmp_path / "p", cfg, tensors)
    with pytest.raises(ValueError, match="observation must have 11"):
        MlpPolicy(cfg, {k: np.zeros(s, np.float32) for k, s in cfg.tensor_shapes().items()}).act(np.zeros(4))
