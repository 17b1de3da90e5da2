
import numpy as np
import pytest

from sim_bridge.data.collect import collect_maze2d
from sim_bridge.data.dataset_io import DatasetError, load_dataset, save_dataset
from rgg_ros.tasks.maze_geometry import MazeGeometry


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


def _tiny_arrays(n: int = 20) -> dict:
    rng = np.random.default_rng(0)
    return {"observations": rng.normal(size=(n, 4)).astype(np.float32),
            "actions": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
            "rewards": np.zeros(n, np.float32), "terminals": np.zeros(n, bool),
            "timeouts": np.zeros(n, bool), "infos/goal": rng.normal(size=(n, 2)).astype(np.float32)}


def _resave_with_matching_sidecar(path, arrays):
    """An npz and a sidecar that agree with each other, whatever the arrays hold."""
    import json

    from sim_bridge.data.dataset_io import content_hash

    np.savez(path, **arrays)
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["content_sha256"] = content_hash(arrays)
    meta["shapes"] = {k: list(v.shape) for k, v in arrays.items()}
    path.with_suffix(".json").write_text(json.dumps(meta))


@pytest.mark.parametrize("key", ["actions", "rewards", "infos/goal", "observations"])
def test_nan_in_any_array_is_refused_by_name(tmp_path, key):
    arrays = _tiny_arrays()
    path = save_dataset(tmp_path, "d", arrays, {})
    arrays[key] = arrays[key].copy()
    arrays[key].reshape(-1)[3] = np.nan
    _resave_with_matching_sidecar(path, arrays)
    with pytest.raises(DatasetError, match=rf"d\.npz: array '{key}' holds NaN"):
        load_dataset(path)
    with pytest.raises(DatasetError, match=key):
        save_dataset(tmp_path, "e", arrays, {})


def test_a_header_claiming_a_huge_shape_is_refused_before_allocating(tmp_path):
    import io
    import json
    import zipfile

    arrays = _tiny_arrays()
    path = save_dataset(tmp_path, "huge", arrays, {})
    header = io.BytesIO()  # an npy header claiming 10**12 float32 rewards (4 TB), then 20 rows of data
    np.lib.format.write_array_header_1_0(header, {"descr": "<f4", "fortran_order": False, "shape": (10**12,)})
    members = {f"{k}.npy": v for k, v in arrays.items() if k != "rewards"}
    with zipfile.ZipFile(path, "w") as z:
        for name, a in members.items():
            buf = io.BytesIO()
            np.save(buf, a)
            z.writestr(name, buf.getvalue())
        z.writestr("rewards.npy", header.getvalue() + arrays["rewards"].tobytes())
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["shapes"]["rewards"] = [10**12]
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"huge\.npz: array 'rewards' header claims shape \(1000000000000,\)"):
        load_dataset(path)


def test_a_forged_header_of_the_same_length_is_refused_by_its_byte_count(tmp_path):
    """Header shapes are compared with the bytes each member holds, not trusted."""
    import json
    import zipfile

    arrays = _tiny_arrays()
    path = save_dataset(tmp_path, "forged", arrays, {})
    members = {}
    with zipfile.ZipFile(path) as z:
        for info in z.infolist():
            members[info.filename] = z.read(info)
    rewards = members["rewards.npy"]
    members["rewards.npy"] = rewards.replace(b"(20,)", b"(99,)")  # same header length, 99 rows claimed
    with zipfile.ZipFile(path, "w") as z:
        for name, blob in members.items():
            z.writestr(name, blob)
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["shapes"]["rewards"] = [99]
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match=r"'rewards' header claims shape \(99,\)"):
        load_dataset(path)


@pytest.mark.parametrize("sidecar, named", [
    ("[1, 2]", "JSON object"),
    ('{"format_version": 1, "content_sha256": 5, "shapes": {}, "params": {}}', "content_sha256"),
    ('{"format_version": 1, "content_sha256": "%s", "shapes": [], "params": {}}' % ("0" * 64), "shapes"),
    ('{"format_version": 1, "content_sha256": "%s", "shapes": {"rewards": 20}, "params": {}}' % ("0" * 64),
     "shapes.rewards"),
    ('{"format_version": 1, "content_sha256": "%s", "shapes": {}, "params": []}' % ("0" * 64), "params"),
    ('{"format_version": 7, "content_sha256": "%s", "shapes": {}, "params": {}}' % ("0" * 64), "format_version"),
    ('{"content_sha256": "%s", "shapes": {}, "params": {}}' % ("0" * 64), "format_version"),
])
def test_a_malformed_sidecar_is_refused_by_key(tmp_path, sidecar, named):
    path = save_dataset(tmp_path, "s", _tiny_arrays(), {})
    path.with_suffix(".json").write_text(sidecar)
    with pytest.raises(DatasetError, match=rf"s\.json: .*{named}"):
        load_dataset(path)


def test_wrong_dtypes_and_row_counts_are_named_from_the_headers(tmp_path):
    arrays = _tiny_arrays()
    path = save_dataset(tmp_path, "t", arrays, {})
    np.savez(path, **(arrays | {"terminals": arrays["terminals"].astype(np.float32)}))
    with pytest.raises(DatasetError, match=r"'terminals' has dtype float32, expected bool"):
        load_dataset(path)
    np.savez(path, **(arrays | {"infos/goal": arrays["infos/goal"][:5]}))
    with pytest.raises(DatasetError, match=r"'infos/goal' has shape \(5, 2\)"):
        load_dataset(path)
