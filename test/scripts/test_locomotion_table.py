"""scripts/locomotion_table.py picks each cell's run by configuration and an explicit rule."""
import json
from pathlib import Path

from rgg_ros.domains import domain_for


def _write(results: Path, name: str, method: str, score: float, **extra) -> None:
    cfg = domain_for("hopper-medium").planner_defaults(method).to_dict()
    r = {"env": "hopper-medium", "planner": method, "seed": 100, "inference": "fast",
         "bundle": "not-the-shipped-one", "sampler": cfg["sampler"], "guidance": cfg["guidance"],
         "selection": cfg["selection"], "score": {"mean": score, "se": 1.0}, **extra}
    (results / f"{name}.json").write_text(json.dumps(r))


def test_a_run_recorded_before_a_selection_setting_existed_is_found(tmp_path, load_script):
    table = load_script("locomotion_table")
    _write(tmp_path, "hopper-medium-diffuser-seeds100-114", "diffuser", 58.7)
    r = json.loads((tmp_path / "hopper-medium-diffuser-seeds100-114.json").read_text())
    for key in ("restorations", "restoration_steps"):     # settings added later, at their defaults
        r["selection"].pop(key)
    (tmp_path / "hopper-medium-diffuser-seeds100-114.json").write_text(json.dumps(r))
    got = table.default_result(tmp_path, "hopper-medium", "diffuser", seed=100, inference="fast")
    assert got is not None and got["score"]["mean"] == 58.7


def test_runs_are_matched_on_seed_inference_and_configuration(tmp_path, load_script):
    table = load_script("locomotion_table")
    _write(tmp_path, "hopper-medium-rgg-other", "rgg", 50.0, inference="eager")
    assert table.default_result(tmp_path, "hopper-medium", "rgg", seed=100, inference="fast") is None
    assert table.default_result(tmp_path, "hopper-medium", "rgg", seed=0, inference="eager") is None
    _write(tmp_path, "hopper-medium-rgg-beta10", "rgg", 70.0)
    r = json.loads((tmp_path / "hopper-medium-rgg-beta10.json").read_text())
    r["guidance"]["beta"] = 10.0                        # a study of another setting: not the default
    (tmp_path / "hopper-medium-rgg-beta10.json").write_text(json.dumps(r))
    assert table.default_result(tmp_path, "hopper-medium", "rgg", seed=100, inference="fast") is None


def test_a_rerun_on_another_host_is_not_preferred_over_the_plain_run(tmp_path, load_script):
    table = load_script("locomotion_table")
    _write(tmp_path, "hopper-medium-rgg-host-a", "rgg", 46.2)   # sorts first by name
    _write(tmp_path, "hopper-medium-rgg", "rgg", 50.2)
    got = table.default_result(tmp_path, "hopper-medium", "rgg", seed=100, inference="fast")
    assert got["score"]["mean"] == 50.2
