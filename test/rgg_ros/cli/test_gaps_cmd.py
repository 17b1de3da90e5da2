"""`rgg gaps` on a fresh checkout: the default dataset is made; a named missing one names its command."""
import json

from rgg_ros.cli.main import main

TINY = ["--plans", "4", "--data-steps", "2000", "--n-samples", "1", "--restore-steps", "2", "--n-real", "50",
        "--k", "2", "--n-boot", "10", "--no-execute", "--no-progress"]


def test_gaps_generates_a_missing_default_dataset(tiny_bundle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["gaps", "--bundle", str(tiny_bundle), "--out", "gaps.json", *TINY]) == 0
    assert (tmp_path / "data" / "maze2d-umaze.npz").is_file() and (tmp_path / "data" / "maze2d-umaze.json").is_file()
    res = json.loads((tmp_path / "gaps.json").read_text())
    assert res["n_plans"] == 4 and res["data"] == "data/maze2d-umaze.npz"


def test_gaps_names_the_command_that_makes_a_missing_named_dataset(tiny_bundle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["gaps", "--bundle", str(tiny_bundle), "--data", "elsewhere/maze2d-umaze.npz", "--out", "g.json",
                 *TINY]) == 2
    err = capsys.readouterr().err
    assert "elsewhere/maze2d-umaze.npz: dataset file not found" in err
    assert "`rgg data maze2d-umaze --steps 2000 --seed 0 --out elsewhere`" in err
    assert not (tmp_path / "elsewhere").exists() and not (tmp_path / "data").exists()
