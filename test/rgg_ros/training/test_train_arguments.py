"""``rgg train`` refuses bad arguments by name before reading data or taking a step."""
import pytest

from rgg_ros.cli.main import main


@pytest.mark.parametrize("extra, named", [
    (["--batch-size", "0"], "--batch-size"),
    (["--steps", "-1"], "--steps"),
    (["--steps", "0"], "--steps"),
    (["--checkpoint-every", "0"], "--checkpoint-every"),
    (["--stride", "0"], "--stride"),
    (["--horizon", "30"], "--horizon 30 must be a multiple of --stride 4"),
    (["--lr", "nan"], "--lr"),
    (["--n-timesteps", "0"], "--n-timesteps"),
    (["--dim-mults", "1,x"], "--dim-mults"),
    (["--time-budget-min", "-1"], "--time-budget-min"),
])
def test_bad_diffuser_arguments_are_refused_by_flag(tmp_path, monkeypatch, capsys, extra, named):
    monkeypatch.chdir(tmp_path)
    data = tmp_path / "d.npz"  # never read: the arguments are refused first
    rc = main(["train", "diffuser", "--env", "maze2d-umaze", "--data", str(data), "--run-dir", "run",
               "--no-progress", *extra])
    assert rc == 2
    err = capsys.readouterr().err
    assert named in err and "must be" in err, err
    assert not (tmp_path / "run").exists()


def test_bad_gap_predictor_arguments_are_refused_before_loading_anything(tmp_path, capsys):
    rc = main(["train", "gap-predictor", "--bundle", str(tmp_path / "none"), "--labels", str(tmp_path),
               "--batch-size", "0", "--no-progress"])
    assert rc == 2 and "--batch-size" in capsys.readouterr().err
