import json

import numpy as np
import pytest

from rgg_ros.cli.main import main
from sim_bridge.controllers.mlp_policy import MlpPolicyConfig, save_policy


@pytest.fixture
def policies(tmp_path):
    cfg = MlpPolicyConfig(env="hopper", observation_dim=11, action_dim=3, hidden_sizes=(8,),
                          action_low=(-1.0,) * 3, action_high=(1.0,) * 3)
    for i, role in enumerate(("medium", "best")):
        rng = np.random.default_rng(i)
        save_policy(tmp_path / "policies" / f"hopper-{role}", cfg,
                    {k: rng.normal(0, 0.3, s).astype(np.float32) for k, s in cfg.tensor_shapes().items()})
    return tmp_path / "policies"


def test_rgg_data_hopper_medium_writes_both_formats(policies, tmp_path, capsys):
    rc = main(["data", "hopper-medium", "--steps", "150", "--policies", str(policies), "--out", str(tmp_path / "d"),
               "--minari", "--minari-dir", str(tmp_path / "m"), "--no-progress"])
    assert rc == 0
    meta = json.loads((tmp_path / "d" / "hopper-medium.json").read_text())
    assert meta["shapes"]["observations"] == [150, 11] and (tmp_path / "m" / "hopper-medium-v0").is_dir()
    assert "wrote" in capsys.readouterr().out


def test_relative_out_and_minari_folders(policies, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MINARI_DATASETS_PATH", raising=False)
    assert main(["data", "hopper-medium", "--steps", "120", "--policies", str(policies), "--out", "d",
                 "--minari", "--no-progress"]) == 0
    from sim_bridge.data.minari_export import load_minari_dataset
    assert load_minari_dataset("hopper-medium-v0", "d/minari").total_steps == 120


@pytest.mark.parametrize("argv,message", [
    (["hopper-medium", "--env", "hopper"], "--env do not apply to `rgg data hopper-medium`"),
    (["hopper-medium", "--noise", "0.3"], "--noise do not apply"),
    (["maze2d-umaze", "--minari"], "--minari do not apply to `rgg data maze2d-umaze`"),
    (["policy"], "needs --env"),
    (["policy", "--env", "ant"], "unknown locomotion env 'ant'"),
    (["policy", "--env", "hopper", "--time-budget-min", "-1"], "--time-budget-min must be finite and positive"),
    (["policy", "--env", "hopper", "--minari"], "--minari do not apply to `rgg data policy`"),
    (["hopper-expert"], "unknown locomotion dataset 'hopper-expert'"),
    (["hopper-medium", "--steps", "0"], "--steps must be >= 1"),
])
def test_bad_arguments_are_refused_by_name(argv, message, tmp_path, capsys):
    assert main(["data", *argv, "--out", str(tmp_path), "--no-progress"]) == 2
    assert message in capsys.readouterr().err


def test_a_missing_policy_names_the_command_that_makes_it(tmp_path, capsys):
    assert main(["data", "walker2d-medium", "--policies", str(tmp_path), "--out", str(tmp_path), "--no-progress"]) == 2
    assert "rgg data policy --env walker2d" in capsys.readouterr().err
