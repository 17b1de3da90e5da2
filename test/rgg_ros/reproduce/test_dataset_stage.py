"""The data stage from a dataset named with --dataset: a D4RL-layout file converted under the
pipeline's folder and rerun when the file changes; an npz of ours read where it is (never written or removed)."""
import os

import numpy as np
import pytest

from rgg_ros.cli.main import main
from rgg_ros.reproduce.budgets import SMOKE
from rgg_ros.reproduce.pipeline import run_stages
from rgg_ros.reproduce.records import FRESH, SKIP, read_record
from rgg_ros.reproduce.stages import DatasetStage, Execution, Layout


@pytest.fixture(scope="module")
def our_npz(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    assert main(["data", "hopper-medium", "--steps", "300", "--out", str(out), "--no-progress"]) == 0
    return out / "hopper-medium.npz"


def data_stage_once(layout: Layout, dataset: str) -> str:
    stage = DatasetStage(layout, SMOKE, dataset, Execution()).stage()
    return run_stages([stage], layout.records, log=lambda s: None)[0].action


def test_a_d4rl_file_is_converted_under_the_pipeline_and_a_changed_file_reruns(our_npz, tmp_path):
    import h5py

    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

    arrays = load_locomotion_dataset(our_npz)[0]
    hdf5 = tmp_path / "hopper-medium-v2.hdf5"

    def write(rows: int):
        with h5py.File(hdf5, "w") as f:
            for key in ("observations", "actions", "rewards", "terminals", "timeouts", "next_observations"):
                f.create_dataset(key, data=arrays[key][:rows])

    write(300)
    layout = Layout(tmp_path / "out", "hopper-medium")
    assert data_stage_once(layout, f"d4rl:{hdf5}") == FRESH
    converted = sorted((layout.data_dir).rglob("*.npz"))
    assert len(converted) == 1 and read_record(layout.records, "data").settings["source"] == f"d4rl:{hdf5}"
    assert data_stage_once(layout, f"d4rl:{hdf5}") == SKIP
    first = read_record(layout.records, "data").output_sha256
    write(250)
    os.utime(hdf5, ns=(1, 1))            # another file: another size and time stamp
    assert data_stage_once(layout, f"d4rl:{hdf5}") == FRESH
    assert read_record(layout.records, "data").output_sha256 != first
    assert np.load(sorted(layout.data_dir.rglob("*.npz"))[0])["observations"].shape[0] == 250


def test_an_npz_of_ours_is_read_where_it_is_and_a_missing_one_is_named(our_npz, tmp_path):
    layout = Layout(tmp_path / "out", "hopper-medium")
    assert data_stage_once(layout, f"npz:{our_npz}") == FRESH
    assert read_record(layout.records, "data").output_sha256 and not layout.data_dir.exists()
    assert our_npz.is_file()
    with pytest.raises(FileNotFoundError, match="missing.npz: dataset file not found"):
        data_stage_once(layout, f"npz:{our_npz.with_name('missing.npz')}")
