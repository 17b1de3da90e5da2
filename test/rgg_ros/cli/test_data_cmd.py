import json

from rgg_ros.cli.main import main


def test_rgg_data_writes_a_verified_dataset(tmp_path, capsys):
    rc = main(["data", "maze2d-umaze", "--steps", "2000", "--seed", "1", "--out", str(tmp_path), "--no-progress"])
    assert rc == 0
    meta = json.loads((tmp_path / "maze2d-umaze.json").read_text())
    assert meta["params"]["steps"] == 2000 and meta["params"]["collection"]["states_in_wall"] == 0
    assert "steps/s" in capsys.readouterr().out


def test_rgg_data_unknown_maze_is_a_clear_error(tmp_path, capsys):
    rc = main(["data", "maze2d-huge", "--steps", "10", "--out", str(tmp_path), "--no-progress"])
    assert rc == 2
    assert "unknown maze 'maze2d-huge'" in capsys.readouterr().err
