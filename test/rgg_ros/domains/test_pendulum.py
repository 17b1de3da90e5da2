"""The inverted pendulum, a family added as docs/new-task.md says: from a Minari dataset laid out
as the official one to a trained Diffuser and a scored closed-loop episode, with the domain's
state check and the simulator's dynamics check on it."""
import json

import numpy as np
import pytest

from rgg_ros.cli.main import main
from rgg_ros.domains import domain_for
from rgg_ros.domains.base import PlanningInputError
from rgg_ros.tasks.families import PENDULUM, family_of

from ...conftest import PENDULUM_ID

UPRIGHT = np.zeros(4)


def test_the_dataset_is_minaris_own_on_the_official_id_env_spec_and_spaces(pendulum_trained, monkeypatch):
    import minari

    _, root, _ = pendulum_trained
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    ds = minari.load_dataset(PENDULUM_ID)
    assert ds.env_spec.id == "InvertedPendulum-v5" and ds.env_spec.max_episode_steps == 1000
    assert ds.observation_space.shape == (4,) and ds.action_space.shape == (1,)
    assert ds.total_steps >= 2000 and ds.storage.metadata["ref_max_score"] == 1000.0


def test_training_took_the_env_from_the_dataset_and_eval_scores_with_its_references(
        pendulum_trained, in_pendulum_work, capsys):
    work, _, bundle = pendulum_trained
    cfg = json.loads((bundle / "config.json").read_text())
    assert cfg["model"]["env"] == "invertedpendulum-medium" and "imported/minari" in cfg["training"]["data"]["path"]
    assert (cfg["model"]["observation_dim"], cfg["model"]["action_dim"]) == (4, 1)
    out = work / "eval.json"
    assert main(["eval", "--bundle", str(bundle), "--dataset", f"minari:{PENDULUM_ID}", "--planner", "diffuser",
                 "--episodes", "1", "--max-steps", "10", "--out", str(out), "--no-progress"]) == 0
    r = json.loads(out.read_text())
    episode = r["per_episode"][0]
    assert 1 <= episode["steps"] <= 10 and episode["return"] == episode["steps"]   # 1 per step upright
    assert episode["score"] == pytest.approx(100 * (episode["return"] - 5.01) / (1000 - 5.01))
    assert r["score_references"]["source"].startswith(f"minari:{PENDULUM_ID}")
    assert r["dynamics_check"]["threshold"] > 0 and r["dynamics_check"]["noise_floor"] < 1e-3
    assert f"normalized with minari:{PENDULUM_ID}" in capsys.readouterr().out


def test_the_domain_plans_the_cart_and_pole_and_refuses_a_state_off_its_rail():
    domain = domain_for("invertedpendulum-medium")
    assert family_of("invertedpendulum-medium") == PENDULUM == domain.family and domain.closed_loop
    assert not domain.value_guided and domain.control_dt == pytest.approx(0.04)
    np.testing.assert_array_equal(domain.check_start(UPRIGHT), UPRIGHT)
    with pytest.raises(PlanningInputError, match="start slider = 1.500 is outside its range"):
        domain.check_start([1.5, 0.0, 0.0, 0.0])
    with pytest.raises(PlanningInputError, match="4 values"):
        domain.check_start([0.0, 0.0])
    low, high = domain.action_bounds()
    assert low.tolist() == [-3.0] and high.tolist() == [3.0]


def test_the_dynamics_check_passes_recorded_steps_and_flags_the_transitions_around_a_teleported_cart():
    from rgg_ros.domains.dynamics_check import measure_dynamics_scale
    from sim_bridge.data.pendulum_minari import collect

    arrays = collect(300, 0, 1.0).arrays
    domain = domain_for("invertedpendulum-medium")
    scale = measure_dynamics_scale(domain.check_simulator(), arrays)
    assert scale.noise_floor < 1e-6 < scale.threshold       # the check reproduces the simulator's own steps
    domain = type(domain)("invertedpendulum-medium", scale)
    states, actions = arrays["observations"][:5].astype(np.float64), arrays["actions"][:5].astype(np.float64)
    flags, errors = domain.judge_plan(states, actions)
    assert not flags.any() and errors.max() < 1e-4
    states[2, 0] += 0.3                                       # the cart jumps 30 cm at knot 2
    flags, _ = domain.judge_plan(states, actions)
    assert flags.tolist() == [False, True, True, False]
    domain.close()


def test_an_unknown_level_names_the_pendulums_envs():
    with pytest.raises(ValueError, match="unknown pendulum dataset 'invertedpendulum-hard'; known: "
                                         "invertedpendulum-medium|expert"):
        domain_for("invertedpendulum-hard")
