
import numpy as np
import pytest

from sim_bridge.data.collect import collect_maze2d
from sim_bridge.data.dataset_io import DatasetError, load_dataset, save_dataset
from sim_bridge.envs.geometry import MazeGeometry


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    arrays, stats, params = collect_maze2d("maze2d-large", 6000, seed=3, progress=False)
    path = save_dataset(tmp_path_factory.mktemp("data"), "maze2d-large", arrays, params)
    return path, arrays, stats


def test_dataset_has_d4rl_keys_and_no_state_in_a_wall(small_dataset):
    path, arrays, stats = small_dataset
    loaded, meta = load_dataset(path)
    assert set(loaded) == {"observations", "actions", "rewards", "terminals", "timeouts", "infos/goal"}
    assert loaded["observations"].shape == (6000, 4)
    assert meta["params"]["seed"] == 3
    g = MazeGeometry("maze2d-large")
    assert not g.in_wall(loaded["observations"][:, :2].astype(float), radius=0.0).any()
    assert stats.states_in_wall == 0 and stats.goals_reached > 10
    assert loaded["timeouts"][799] and loaded["timeouts"][-1] and loaded["timeouts"].sum() == 8
    assert np.all(np.abs(loaded["actions"]) <= 1.0)


def test_same_maze_steps_seed_gives_the_same_data(small_dataset, tmp_path):
    _, arrays, _ = small_dataset
    again, _, _ = collect_maze2d("maze2d-large", 6000, seed=3, progress=False)
    other, _, _ = collect_maze2d("maze2d-large", 6000, seed=4, progress=False)
    for k in arrays:
        np.testing.assert_array_equal(arrays[k], again[k])
    assert not np.array_equal(arrays["observations"], other["observations"])


def test_truncated_file_is_rejected_with_its_name(small_dataset, tmp_path):
    path, arrays, _ = small_dataset
    bad = save_dataset(tmp_path, "cut", arrays, {})
    data = bad.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match=r"cut\.npz.*truncated"):
        load_dataset(bad)


def test_edited_file_is_rejected_by_the_hash(small_dataset, tmp_path):
    _, arrays, _ = small_dataset
    edited = dict(arrays)
    path = save_dataset(tmp_path, "edit", arrays, {})
    edited["rewards"] = arrays["rewards"].copy()
    edited["rewards"][0] += 1
    np.savez(path, **edited)
    with pytest.raises(DatasetError, match="hash"):
        load_dataset(path)


def test_shorter_arrays_and_missing_sidecar_are_named(small_dataset, tmp_path):
    _, arrays, _ = small_dataset
    path = save_dataset(tmp_path, "short", arrays, {})
    np.savez(path, **{k: v[:100] for k, v in arrays.items()})
    with pytest.raises(DatasetError, match="observations.*sidecar says"):
        load_dataset(path)
    path.with_suffix(".json").unlink()
    with pytest.raises(DatasetError, match="sidecar"):
        load_dataset(path)
    with pytest.raises(DatasetError, match="not found"):
        load_dataset(tmp_path / "nope.npz")


def test_saving_a_malformed_dataset_is_refused(small_dataset, tmp_path):
    _, arrays, _ = small_dataset
    bad = dict(arrays)
    bad["actions"] = arrays["actions"][:, :1]
    with pytest.raises(DatasetError, match="actions"):
        save_dataset(tmp_path, "bad", bad, {})
    assert not (tmp_path / "bad.npz").exists()
