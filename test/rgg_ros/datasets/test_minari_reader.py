"""Minari datasets with the official ids, env specs and spaces, read offline into our rows."""
import numpy as np
import pytest

from rgg_ros.datasets.imported import reference_of
from rgg_ros.datasets.resolve import resolve_foreign
from rgg_ros.datasets.source import parse_source

from .conftest import HOPPER_REFS, UMAZE_REFS, create


def test_a_hopper_dataset_becomes_our_npz_with_its_episodes_and_reference_returns(hopper_minari, hopper_arrays,
                                                                                    tmp_path):
    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

    resolved = resolve_foreign(parse_source(f"minari:{hopper_minari}"), root=tmp_path / "imported")
    assert resolved.env == "hopper-medium"
    arrays, meta = load_locomotion_dataset(resolved.path)       # what training reads
    for key in ("observations", "actions", "rewards", "terminals", "timeouts", "next_observations"):
        np.testing.assert_allclose(arrays[key], hopper_arrays[key], rtol=1e-6, err_msg=key)
    assert arrays["terminals"].sum() > 0 and arrays["timeouts"].sum() > 0   # falls and time limits both kept
    assert meta["params"]["gym_id"] == "Hopper-v5"
    ref = reference_of(resolved.path)
    assert (ref.random, ref.expert) == HOPPER_REFS and "ref_min_score" in ref.source
    stamp = resolved.path.stat().st_mtime_ns
    assert resolve_foreign(parse_source(f"minari:{hopper_minari}"), root=tmp_path / "imported").path == resolved.path
    assert resolved.path.stat().st_mtime_ns == stamp            # converted once


def test_pointmaze_dict_observations_become_positions_velocities_and_goals(umaze_minari, umaze_episodes, tmp_path):
    from sim_bridge.data.dataset_io import load_dataset

    resolved = resolve_foreign(parse_source(f"minari:{umaze_minari}"), root=tmp_path)
    assert resolved.env == "maze2d-umaze" and (resolved.reference.random, resolved.reference.expert) == UMAZE_REFS
    arrays, _ = load_dataset(resolved.path)
    _, buffers = umaze_episodes
    obs = np.concatenate([b.observations["observation"][:-1] for b in buffers])
    goals = np.concatenate([b.observations["desired_goal"][:-1] for b in buffers])
    np.testing.assert_allclose(arrays["observations"], obs, rtol=1e-6)
    np.testing.assert_allclose(arrays["infos/goal"], goals, rtol=1e-6)
    ends = np.flatnonzero(arrays["timeouts"])
    assert ends.tolist() == (np.cumsum([len(b.actions) for b in buffers]) - 1).tolist()   # episodes kept


def test_a_missing_dataset_is_one_line_naming_the_download_command(minari_root, tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        resolve_foreign(parse_source("minari:D4RL/pointmaze/large-v2"), root=tmp_path)
    assert "\n" not in str(e.value) and "`minari download D4RL/pointmaze/large-v2`" in str(e.value)


def test_another_observation_layout_is_refused_naming_the_sizes(minari_root, tmp_path):
    import gymnasium as gym
    from minari.data_collector import EpisodeBuffer

    buffer = EpisodeBuffer(id=0, observations=np.zeros((4, 5)), actions=np.zeros((3, 3), np.float32),
                           rewards=[0.0] * 3, terminations=[False] * 3, truncations=[False, False, True])
    create("mujoco/hopper/medium-v0", [buffer], "Hopper-v5", HOPPER_REFS,
           observation_space=gym.spaces.Box(-np.inf, np.inf, (5,)))
    with pytest.raises(ValueError, match="observations of size 5 and actions of size 3, hopper-medium has 11 and 3"):
        resolve_foreign(parse_source("minari:mujoco/hopper/medium-v0"), root=tmp_path)


def test_an_env_we_do_not_simulate_is_refused_by_name(minari_root, tmp_path):
    from minari.data_collector import EpisodeBuffer

    buffer = EpisodeBuffer(id=0, observations=np.zeros((3, 8)), actions=np.zeros((2, 2), np.float32),
                           rewards=[0.0] * 2, terminations=[False, True], truncations=[False, False])
    create("mujoco/swimmer/medium-v0", [buffer], "Swimmer-v5", (0.0, 1.0))
    with pytest.raises(ValueError, match="collected on 'Swimmer-v5', which no env of ours simulates"):
        resolve_foreign(parse_source("minari:mujoco/swimmer/medium-v0"), root=tmp_path)


def test_an_env_given_must_agree_with_the_datasets(hopper_minari, tmp_path):
    with pytest.raises(ValueError, match="the dataset is for hopper-medium, not --env walker2d-medium"):
        resolve_foreign(parse_source(f"minari:{hopper_minari}"), env="walker2d-medium", root=tmp_path)


def test_a_truncated_dataset_file_is_refused_by_name(hopper_minari, minari_root, tmp_path):
    data = next((minari_root / hopper_minari / "data").glob("*.hdf5"))
    data.write_bytes(data.read_bytes()[:2000])
    with pytest.raises(ValueError, match=f"minari:{hopper_minari}: (unreadable|truncated)"):
        resolve_foreign(parse_source(f"minari:{hopper_minari}"), root=tmp_path)
