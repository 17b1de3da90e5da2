import numpy as np
import pytest

from sim_bridge.data.dataset_io import DatasetError, save_dataset
from sim_bridge.data.dataset_parts import EPISODE_ENDS_NAME, join, main, split
from sim_bridge.data.locomotion_datasets import load_locomotion_dataset, locomotion_schema

ENV = "hopper"


def replay_like(episodes=(7, 5, 9)) -> dict[str, np.ndarray]:
    """Rows of consecutive episodes, each next observation the next row's within an episode."""
    rng = np.random.default_rng(0)
    obs, nxt, terminals, timeouts = [], [], [], []
    for length in episodes:
        states = rng.normal(size=(length + 1, 11)).astype(np.float32)
        obs.append(states[:-1])
        nxt.append(states[1:])
        terminals += [False] * (length - 1) + [True]
        timeouts += [False] * length
    n = sum(episodes)
    return {"observations": np.concatenate(obs), "next_observations": np.concatenate(nxt),
            "actions": rng.uniform(-1, 1, (n, 3)).astype(np.float32),
            "rewards": rng.normal(size=n).astype(np.float32),
            "terminals": np.array(terminals), "timeouts": np.array(timeouts)}


@pytest.fixture
def dataset(tmp_path):
    arrays = replay_like()
    return save_dataset(tmp_path / "data", "hopper-medium-replay", arrays, {"env": ENV},
                        schema=locomotion_schema(ENV)), arrays


def test_split_parts_join_back_to_the_same_arrays_and_sidecar(dataset, tmp_path):
    npz, arrays = dataset
    files = split(npz, tmp_path / "parts", max_bytes=300)     # a few rows a part
    parts = sorted(f.name for f in files if f.name.startswith("part"))
    assert len(parts) >= 3
    with np.load(tmp_path / "parts" / EPISODE_ENDS_NAME) as f:
        assert list(f["rows"]) == [6, 11, 20]                  # each episode's last row only
    out = join(tmp_path / "parts", tmp_path / "again" / "hopper-medium-replay.npz")
    loaded, meta = load_locomotion_dataset(out)                # verifies the content hash
    assert all(np.array_equal(loaded[k], arrays[k]) for k in arrays)
    assert meta["params"] == {"env": ENV}


def test_an_edited_or_missing_part_is_refused_by_name(dataset, tmp_path):
    npz, arrays = dataset
    split(npz, tmp_path / "parts", max_bytes=300)
    edited = dict(np.load(tmp_path / "parts" / "part001.npz"))
    edited["rewards"] = edited["rewards"] + 1
    np.savez_compressed(tmp_path / "parts" / "part001.npz", **edited)
    with pytest.raises(DatasetError, match="do not hash as the sidecar says"):
        join(tmp_path / "parts", tmp_path / "out.npz")
    assert not (tmp_path / "out.npz").exists()                 # nothing written from bad parts
    (tmp_path / "parts" / "part002.npz").unlink()
    assert main(["join", str(tmp_path / "parts"), str(tmp_path / "out.npz")]) == 2
    with pytest.raises(DatasetError, match="part002.npz: a part the index names is missing"):
        join(tmp_path / "parts", tmp_path / "out.npz")


def test_a_damaged_dataset_is_not_split(dataset, tmp_path):
    npz, arrays = dataset
    arrays = dict(arrays, rewards=arrays["rewards"] * 2)
    np.savez(npz, **arrays)                                    # bytes no longer the sidecar's hash
    with pytest.raises(DatasetError, match="does not match its sidecar"):
        split(npz, tmp_path / "parts")
