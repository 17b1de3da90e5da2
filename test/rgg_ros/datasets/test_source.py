import pytest

from rgg_ros.datasets.source import DatasetSource, parse_source


def test_the_three_forms_parse_and_anything_else_names_them():
    assert parse_source("minari:D4RL/pointmaze/large-v2") == DatasetSource("minari", "D4RL/pointmaze/large-v2")
    assert parse_source("d4rl:path/hopper-medium-v2.hdf5").location == "path/hopper-medium-v2.hdf5"
    assert str(parse_source("npz:data/hopper-medium.npz")) == "npz:data/hopper-medium.npz"
    for bad in ("data/hopper-medium.npz", "hf:x/y", "minari:", "minari:  "):
        with pytest.raises(ValueError, match="expected npz:PATH.npz, minari:DATASET_ID or d4rl:PATH.hdf5"):
            parse_source(bad)
