"""Result summaries: paired differences against the run on the same seeds, per-plan records dropped."""
import csv
import json

import pytest

from rgg_ros.research.result_summary import paired_difference, write_eval_summaries, write_plan_summaries


def _eval(planner, scores, n_samples=1, bundle="b"):
    return {"env": "maze2d-umaze", "planner": planner, "episodes": len(scores), "seed": 0, "multi_task": False,
            "strict_walls": False, "bundle": bundle, "sampler": {"sampler": "ddim", "n_steps": 8},
            "config": {"n_samples": n_samples}, "score": {"mean": sum(scores) / len(scores), "se": 1.0},
            "score_strict_walls": {"mean": 0.0, "se": 0.0}, "success_rate": 1.0, "artifact_rate": 0.0,
            "artifact_rate_inflated": 0.0, "collision_rate": 0.0, "latency_ms": {"p50": 5.0},
            "per_episode": [{"seed": i, "score": s, "score_strict": s} for i, s in enumerate(scores)]}


def test_paired_difference_uses_shared_seeds_only():
    mean, se = paired_difference({0: 1.0, 1: 2.0, 2: 3.0}, {0: 2.0, 1: 4.0, 9: 100.0})
    assert mean == pytest.approx(1.5) and se == pytest.approx(0.5)
    assert paired_difference({0: 1.0}, {0: 2.0}) is None


def test_summaries_pair_with_the_diffuser_run_of_the_same_bundle(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "diffuser.json").write_text(json.dumps(_eval("diffuser", [1.0, 2.0, 3.0])))
    (tmp_path / "a" / "other-bundle.json").write_text(json.dumps(_eval("diffuser", [9.0, 9.0, 9.0], bundle="c")))
    (tmp_path / "b" / "rgg.json").write_text(json.dumps(_eval("rgg", [2.0, 4.0, 6.0], n_samples=8)))
    (tmp_path / "b" / "gaps.json").write_text(json.dumps({"auroc": {"gap": 0.8}, "plans": [{"i": 0}, {"i": 1}]}))
    assert len(write_eval_summaries(tmp_path)) == 2
    row = next(csv.DictReader((tmp_path / "b" / "summary.csv").open()))
    assert float(row["paired_vs_diffuser_score"]) == pytest.approx(2.0) and row["paired_vs_diffuser_file"] == "a/diffuser.json"
    assert row["paired_vs_gap_rank_score"] == ""
    (summary,) = write_plan_summaries(tmp_path)
    assert json.loads(summary.read_text()) == {"auroc": {"gap": 0.8}, "per_plan_records": "dropped: 2 plans"}
