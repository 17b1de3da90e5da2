import json

import numpy as np
import pytest

from sim_bridge.controllers.mlp_policy import MlpPolicy, MlpPolicyConfig, save_policy
from sim_bridge.data.dataset_io import DatasetError
from sim_bridge.data.locomotion_datasets import (build_locomotion_dataset, generate_locomotion_dataset,
                                                 load_locomotion_dataset, parse_dataset_name, replay_from_buffer,
                                                 save_replay)
from sim_bridge.data.locomotion_rollout import rollout_policy
from sim_bridge.data.minari_export import episode_bounds, load_minari_dataset
from rgg_ros.tasks.locomotion_spec import normalized_score

KEYS = {"observations", "actions", "rewards", "terminals", "timeouts", "next_observations"}


def publish(policies, role, seed, env="hopper"):
    cfg = MlpPolicyConfig(env=env, observation_dim=11, action_dim=3, hidden_sizes=(16,),
                          action_low=(-1.0,) * 3, action_high=(1.0,) * 3, source={"role": role})
    rng = np.random.default_rng(seed)
    save_policy(policies / f"{env}-{role}", cfg,
                {k: rng.normal(0, 0.3, s).astype(np.float32) for k, s in cfg.tensor_shapes().items()})


@pytest.fixture
def policies(tmp_path):
    root = tmp_path / "policies"
    publish(root, "medium", 0)
    publish(root, "best", 1)
    return root


def test_rollouts_are_deterministic_for_a_seed(policies):
    act = MlpPolicy.load(policies / "hopper-medium").act
    a, sa = rollout_policy("hopper", act, 300, seed=5, sample=True, progress=False)
    b, _ = rollout_policy("hopper", act, 300, seed=5, sample=True, progress=False)
    c, _ = rollout_policy("hopper", act, 300, seed=6, sample=True, progress=False)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(a["observations"], c["observations"])
    assert sa.episodes == int(a["terminals"].sum() + a["timeouts"][:-1].sum()) + bool(a["terminals"][-1])
    # within an episode the next observation is the following row's observation
    ends = a["terminals"] | a["timeouts"]
    np.testing.assert_array_equal(a["next_observations"][:-1][~ends[:-1]], a["observations"][1:][~ends[:-1]])


def test_medium_dataset_keys_shapes_hash(policies, tmp_path):
    result = generate_locomotion_dataset("hopper-medium", steps=250, seed=0, out=tmp_path / "data",
                                         policies_dir=policies, progress=False)
    arrays, meta = load_locomotion_dataset(result.path)
    assert set(arrays) == KEYS and result.rows == 250
    assert arrays["observations"].shape == (250, 11) and arrays["actions"].shape == (250, 3)
    assert arrays["rewards"].shape == (250,) and arrays["terminals"].dtype == bool
    assert arrays["terminals"][-1] or arrays["timeouts"][-1]
    assert meta["params"]["policy"]["sha256"] == MlpPolicy.load(policies / "hopper-medium").content_sha256
    again = generate_locomotion_dataset("hopper-medium", steps=250, seed=0, out=tmp_path / "again",
                                        policies_dir=policies, progress=False)
    assert json.loads(again.path.with_suffix(".json").read_text())["content_sha256"] == meta["content_sha256"]
    with np.load(result.path) as f:
        edited = {k: f[k] for k in f.files}
    edited["rewards"][0] += 1
    np.savez(result.path, **edited)
    with pytest.raises(DatasetError, match="content hash"):
        load_locomotion_dataset(result.path)


def test_medium_expert_is_medium_then_best(policies):
    medium, _, _ = build_locomotion_dataset("hopper-medium", 200, 3, policies, progress=False)
    both, params, stats = build_locomotion_dataset("hopper-medium-expert", 200, 3, policies, progress=False)
    assert len(both["observations"]) == 400 and set(stats) == {"medium", "best"}
    for k in medium:
        np.testing.assert_array_equal(both[k][:200], medium[k])
    assert params["expert_policy"]["sha256"] != params["policy"]["sha256"]


def test_medium_replay_comes_from_the_published_buffer(policies, tmp_path):
    n = 120
    rng = np.random.default_rng(0)
    dones = np.zeros(n, bool)
    dones[[40, 99]] = True
    timeouts = np.zeros(n, bool)
    timeouts[99] = True
    buffer = {"observations": rng.normal(size=(n, 11)), "next_observations": rng.normal(size=(n, 11)),
              "actions": rng.uniform(-1, 1, (n, 3)), "rewards": rng.normal(size=(n, 1)),
              "dones": dones, "timeouts": timeouts}
    arrays = replay_from_buffer(buffer, 110)
    assert arrays["terminals"].nonzero()[0].tolist() == [40] and arrays["timeouts"].nonzero()[0].tolist() == [99, 109]
    save_replay(policies, "hopper", arrays, {"env": "hopper", "rows": 110})
    result = generate_locomotion_dataset("hopper-medium-replay", steps=1, seed=0, out=tmp_path / "d",
                                         policies_dir=policies, minari_dir=tmp_path / "minari", progress=False)
    loaded, meta = load_locomotion_dataset(result.path)
    np.testing.assert_array_equal(loaded["observations"], arrays["observations"])
    assert meta["params"]["kind"] == "medium-replay"
    stats = result.parts["replay"]
    returns = [arrays["rewards"][:41].sum(), arrays["rewards"][41:100].sum(), arrays["rewards"][100:].sum()]
    assert stats["episodes_ended"] == 3
    assert stats["return_mean"] == pytest.approx(np.mean(returns), abs=1e-3)
    assert stats["normalized_score_mean"] == pytest.approx(normalized_score("hopper", np.mean(returns)), abs=1e-3)
    dataset = load_minari_dataset(result.minari_id, tmp_path / "minari")
    assert dataset.total_steps == 110 and dataset.total_episodes == 3


def test_minari_round_trip(policies, tmp_path):
    result = generate_locomotion_dataset("hopper-medium", steps=300, seed=1, out=tmp_path / "data",
                                         policies_dir=policies, minari_dir=tmp_path / "minari", progress=False)
    arrays, _ = load_locomotion_dataset(result.path)
    dataset = load_minari_dataset(result.minari_id, tmp_path / "minari")
    bounds = episode_bounds(arrays["terminals"], arrays["timeouts"])
    assert dataset.total_steps == 300 and dataset.total_episodes == len(bounds)
    for (s, e), episode in zip(bounds, dataset.iterate_episodes()):
        np.testing.assert_allclose(episode.observations[:-1], arrays["observations"][s:e], atol=1e-6)
        np.testing.assert_allclose(episode.observations[-1], arrays["next_observations"][e - 1], atol=1e-6)
        np.testing.assert_allclose(episode.rewards, arrays["rewards"][s:e], atol=1e-6)
        np.testing.assert_array_equal(episode.terminations, arrays["terminals"][s:e])
    # writing again replaces the Minari dataset whole
    generate_locomotion_dataset("hopper-medium", steps=200, seed=1, out=tmp_path / "data",
                                policies_dir=policies, minari_dir=tmp_path / "minari", progress=False)
    assert load_minari_dataset(result.minari_id, tmp_path / "minari").total_steps == 200


def test_bad_names_and_missing_policies_are_refused(policies, tmp_path):
    for bad in ("hopper-expert", "ant-medium", "hopper"):
        with pytest.raises(ValueError, match="unknown locomotion dataset"):
            parse_dataset_name(bad)
    with pytest.raises(FileNotFoundError, match="rgg data policy --env walker2d"):
        build_locomotion_dataset("walker2d-medium", 10, 0, policies, progress=False)
    with pytest.raises(FileNotFoundError, match="--publish-only"):
        build_locomotion_dataset("hopper-medium-replay", 10, 0, policies, progress=False)
    act = MlpPolicy.load(policies / "hopper-medium").act
    with pytest.raises(ValueError, match="steps must be an integer >= 1"):
        rollout_policy("hopper", act, 0, 0, True, progress=False)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        rollout_policy("hopper", act, 10, -1, True, progress=False)
