"""The shared dataset rule: the default dataset is generated, a named one must exist."""
import pytest

from rgg_ros.cli.dataset_source import ensure_dataset


def test_a_named_dataset_under_another_name_says_where_rgg_data_writes(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"it writes .*maze2d-large\.npz; pass --data"):
        ensure_dataset("maze2d-large", tmp_path / "mine.npz", steps=500)


def test_the_default_dataset_is_generated_once(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = ensure_dataset("maze2d-umaze", None, steps=500, progress=False)
    stamp = path.stat().st_mtime_ns
    assert path.is_file() and ensure_dataset("maze2d-umaze", None, steps=500) == path
    assert path.stat().st_mtime_ns == stamp
