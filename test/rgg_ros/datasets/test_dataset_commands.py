"""`rgg train` and `rgg eval` on datasets laid out as the official ones: a few training steps, one
short episode, the env taken from the dataset and the score normalized with its references."""
import json

import pytest

from rgg_ros.cli.main import main

from .conftest import HOPPER_REFS, UMAZE_REFS

TINY = ["--dim", "8", "--dim-mults", "1,2", "--n-timesteps", "8", "--steps", "2", "--batch-size", "4",
        "--checkpoint-every", "2", "--no-progress"]


def train(dataset, bundle, *extra):
    assert main(["train", "diffuser", "--dataset", dataset, "--bundle-out", str(bundle), "--run-dir",
                 str(bundle.parent / f"run-{bundle.name}"), *TINY, *extra]) == 0
    return bundle


def test_hopper_from_minari_trains_and_evaluates_with_the_datasets_references(hopper_minari, tmp_path, monkeypatch,
                                                                                capsys):
    monkeypatch.chdir(tmp_path)
    dataset = f"minari:{hopper_minari}"
    bundle = train(dataset, tmp_path / "hop", "--horizon", "8")
    cfg = json.loads((bundle / "config.json").read_text())
    assert cfg["model"]["env"] == "hopper-medium" and "imported/minari" in cfg["training"]["data"]["path"]
    assert main(["train", "value", "--bundle", str(bundle), "--dataset", dataset, "--steps", "2", "--batch-size", "4",
                 "--checkpoint-every", "2", "--no-progress"]) == 0
    out = tmp_path / "r.json"
    assert main(["eval", "--bundle", str(bundle), "--dataset", dataset, "--planner", "diffuser", "--episodes", "1",
                 "--max-steps", "3", "--n-steps", "2", "--n-samples", "2", "--out", str(out), "--no-progress"]) == 0
    r = json.loads(out.read_text())
    refs = r["score_references"]
    assert (refs["random"], refs["expert"]) == HOPPER_REFS and refs["source"].startswith(dataset)
    episode = r["per_episode"][0]
    assert episode["score"] == pytest.approx(100 * (episode["return"] - HOPPER_REFS[0]) / (HOPPER_REFS[1] - HOPPER_REFS[0]))
    assert r["dynamics_check"]["threshold"] > 0        # scaled on the dataset named, not data/hopper-medium.npz
    assert f"normalized with {dataset}" in capsys.readouterr().out


def test_hopper_from_a_d4rl_file_trains_and_an_env_that_disagrees_is_refused(hopper_hdf5, tmp_path, monkeypatch,
                                                                            capsys):
    monkeypatch.chdir(tmp_path)
    bundle = train(f"d4rl:{hopper_hdf5}", tmp_path / "hop", "--horizon", "8", "--env", "hopper-medium")
    assert json.loads((bundle / "config.json").read_text())["model"]["env"] == "hopper-medium"
    assert main(["train", "diffuser", "--dataset", f"d4rl:{hopper_hdf5}", "--env", "walker2d-medium", *TINY]) != 0
    assert "the dataset is for hopper-medium, not --env walker2d-medium" in capsys.readouterr().err


def test_pointmaze_from_minari_trains_and_evaluates_one_episode(umaze_minari, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    dataset = f"minari:{umaze_minari}"
    bundle = train(dataset, tmp_path / "umaze", "--horizon", "32")
    out = tmp_path / "r.json"
    assert main(["eval", "--bundle", str(bundle), "--dataset", dataset, "--planner", "diffuser", "--episodes", "1",
                 "--batch-size", "1", "--n-steps", "2", "--out", str(out), "--no-progress"]) == 0
    r = json.loads(out.read_text())
    assert r["env"] == "maze2d-umaze" and r["episodes"] == 1
    assert (r["score_references"]["random"], r["score_references"]["expert"]) == UMAZE_REFS
    e = r["per_episode"][0]
    assert e["score"] == pytest.approx(100 * (e["return"] - UMAZE_REFS[0]) / (UMAZE_REFS[1] - UMAZE_REFS[0]))


def test_without_dataset_references_eval_says_it_used_d4rls_table(tiny_bundle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "r.json"
    assert main(["eval", "--env", "maze2d-umaze", "--bundle", str(tiny_bundle), "--planner", "diffuser",
                 "--episodes", "1", "--batch-size", "1", "--n-steps", "2", "--out", str(out), "--no-progress"]) == 0
    refs = json.loads(out.read_text())["score_references"]
    assert refs == {"random": 23.85, "expert": 161.86, "source": "D4RL's reference returns of maze2d-umaze"}


def test_a_missing_minari_id_stops_the_command_with_the_download_line(minari_root, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["train", "diffuser", "--dataset", "minari:mujoco/walker2d/medium-v0", *TINY]) != 0
    err = capsys.readouterr().err
    assert "`minari download mujoco/walker2d/medium-v0`" in err and len(err.strip().splitlines()) == 1
