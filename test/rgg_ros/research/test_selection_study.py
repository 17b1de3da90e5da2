"""RGG's selection step in isolation: hand-checked rates and AUROCs, and the command end to end."""
import json

import numpy as np
import pytest

from rgg_ros.cli.main import main
from rgg_ros.research.selection_study import arrival_fraction, guidance_effect, path_lengths, selection_rates
from rgg_ros.guidance.sample_quality import badness as badness_of
from rgg_ros.guidance.sample_quality import within_task_auroc
from sim_bridge.data.collect import collect_maze2d
from sim_bridge.data.dataset_io import save_dataset


def test_within_task_auroc_only_compares_candidates_of_one_task():
    artifact = np.array([[True, False, False], [True, True, True], [False, False, False]])
    # task 0: the artifact beats one clean candidate, ties the other; tasks 1, 2 have no pairs
    badness = np.array([[2.0, 1.0, 2.0], [9.0, 9.0, 9.0], [-5.0, 0.0, 5.0]])
    assert within_task_auroc(badness, artifact) == pytest.approx(0.75)
    assert within_task_auroc(badness[1:], artifact[1:]) is None


def test_selection_rates_against_first_oracle_and_random():
    artifact = np.array([[True, False], [True, True], [False, True], [False, False]])
    # a criterion that always keeps the second candidate
    keep_second = np.array([[1.0, 0.0]] * 4)
    r = selection_rates({"c": keep_second}, artifact)
    assert r["first"]["artifact_rate"] == pytest.approx(0.5)
    assert r["oracle"]["artifact_rate"] == pytest.approx(0.25)
    assert r["random"]["artifact_rate"] == pytest.approx(0.5)
    assert r["c"]["artifact_rate"] == pytest.approx(0.5)   # tasks 1 and 2 keep an artifact
    assert r["_tasks"] == {"n": 4, "mixed": 2, "all_artifact": 1, "all_clean": 1}
    assert badness_of("realism", [1.0, 2.0]).tolist() == [-1.0, -2.0]
    arrival = np.array([[0.1, 0.9]] * 4)
    r = selection_rates({"c": keep_second}, artifact, {"arrival": arrival})
    assert r["c"]["kept_arrival"] == pytest.approx(0.9) and r["first"]["kept_arrival"] == pytest.approx(0.1)
    assert r["random"]["kept_arrival"] == pytest.approx(0.5)


def test_arrival_fraction_is_the_first_knot_at_the_goal():
    line = np.stack([np.linspace(0, 3, 4), np.zeros(4)], axis=-1)   # knots at x = 0, 1, 2, 3
    plans = np.stack([line, line[::-1]])[None]                       # (1 task, 2 plans, 4, 2)
    goal = np.array([[[2.9, 0.0]]])
    assert arrival_fraction(plans, goal, 0.5).tolist() == [[0.75, 0.0]]
    assert arrival_fraction(plans, np.array([[[9.0, 9.0]]]), 0.5).tolist() == [[1.0, 1.0]]


def test_guidance_effect_counts_flips_and_rgg_pick():
    unguided = {"artifact": np.array([[True, False], [False, False]]), "predicted_gap": np.array([[1.0, 2.0], [0.5, 0.1]]),
                "length": np.array([[3.0, 5.0], [2.0, 2.0]])}
    guided = {"artifact": np.array([[False, False], [True, False]]), "predicted_gap": np.array([[0.5, 1.0], [0.1, 0.4]]),
              "length": np.array([[2.0, 4.0], [1.0, 1.0]])}
    e = guidance_effect(unguided, guided)
    assert e["unguided"]["kept_artifact_rate"] == pytest.approx(0.5)   # task 0 keeps the crossing
    assert e["guided"]["kept_artifact_rate"] == pytest.approx(0.5)     # task 1 keeps the new crossing
    assert e["guided"]["mean_length"] == pytest.approx(2.0) and e["unguided"]["candidate_artifact_rate"] == 0.25
    assert e["flips"] == {"clean_to_artifact": 0.25, "artifact_to_clean": 0.25}
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert path_lengths(square[None]) == pytest.approx([2.0])


def test_selection_command_writes_every_criterion(tiny_bundle_with_gap, tmp_path):
    arrays, _, params = collect_maze2d("maze2d-umaze", 2000, seed=0, progress=False)
    data = save_dataset(tmp_path, "maze2d-umaze", arrays, params)
    out = tmp_path / "sel.json"
    assert main(["research", "selection", "--env", "maze2d-umaze", "--bundle", str(tiny_bundle_with_gap), "--tasks", "6",
                 "--candidates", "3", "--sampler", "ddim", "--n-steps", "2", "--data", str(data),
                 "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["tasks"] == 6 and res["candidates"] == 3
    assert {"first", "oracle", "predicted_gap", "restoration_gap", "batch_gap", "realism", "rarity"} <= set(res["criteria"])
    assert "guidance" not in res
    assert 0.0 <= res["criteria"]["predicted_gap"]["kept_arrival"] <= 1.0
    assert main(["research", "selection", "--env", "maze2d-umaze", "--bundle", str(tiny_bundle_with_gap), "--tasks", "4",
                 "--candidates", "2", "--sampler", "ddim", "--n-steps", "2", "--data", str(data),
                 "--no-restoration-gap", "--guided-alpha", "50", "--out", str(out)]) == 0
    g = json.loads(out.read_text())["guidance"]
    assert g["alpha"] == 50 and g["grad_at"] == "noisy" and set(g) == {"alpha", "grad_at", "t_stopgrad", "unguided", "guided", "flips"}
    # the same noise: only the gradient differs, and it lowers the predicted gap
    assert g["guided"]["mean_predicted_gap"] < g["unguided"]["mean_predicted_gap"]
    assert main(["research", "selection", "--env", "maze2d-large", "--bundle", str(tiny_bundle_with_gap), "--tasks", "2",
                 "--data", str(data), "--out", str(out)]) == 2
