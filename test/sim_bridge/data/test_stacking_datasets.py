"""Stacking demonstrations: deterministic chunks, resumable runs, a checked dataset."""
import numpy as np
import pytest

from sim_bridge.data.dataset_io import DatasetError, load_dataset
from sim_bridge.data.stacking_datasets import (SCHEMA, DemoRun, chunk_file, collect_chunk,
                                               generate_stacking_dataset, read_chunk)


def test_a_chunk_depends_on_seed_and_index_only():
    run = DemoRun(demos=4, seed=5, per_chunk=1)
    a, b = collect_chunk(run, 2), collect_chunk(run, 2)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
    assert not np.array_equal(collect_chunk(run, 1)["observations"], a["observations"])


def test_generate_then_resume_and_extend(tmp_path):
    path, summary = generate_stacking_dataset(2, 0, tmp_path, per_chunk=1, progress=False)
    arrays, meta = load_dataset(path, schema=SCHEMA)
    assert summary["demos"] == 2 and summary["full_towers"] == 2
    assert arrays["observations"].shape == (2 * 384, 39) and arrays["timeouts"].sum() == 2
    first = read_chunk(chunk_file(tmp_path / "kuka-stacking.chunks", 0))
    # a larger run reuses the finished chunks (same bytes) and adds one
    _, more = generate_stacking_dataset(3, 0, tmp_path, per_chunk=1, progress=False)
    arrays3, _ = load_dataset(path, schema=SCHEMA)
    np.testing.assert_array_equal(arrays3["observations"][:384], first["observations"])
    assert more["demos"] == 3 and more["seconds_collecting"] < summary["seconds_collecting"] * 2


def test_a_run_with_another_seed_is_refused_in_the_same_folder(tmp_path):
    generate_stacking_dataset(1, 0, tmp_path, per_chunk=1, progress=False)
    with pytest.raises(ValueError, match="another run"):
        generate_stacking_dataset(1, 1, tmp_path, per_chunk=1, progress=False)


def test_a_truncated_dataset_is_refused_by_name(tmp_path):
    path, _ = generate_stacking_dataset(1, 0, tmp_path, per_chunk=1, progress=False)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="kuka-stacking.npz"):
        load_dataset(path, schema=SCHEMA)
