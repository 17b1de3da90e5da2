"""Which stages a run skips, resumes or reruns, read from the stage records (stages stand in for
the real commands here: each writes a file whose content is its settings and inputs)."""
import json
from pathlib import Path

from rgg_ros.reproduce.pipeline import Stage, run_stages
from rgg_ros.reproduce.records import (DONE, FRESH, RESUME, RUNNING, SKIP, StageRecord, decide, read_record,
                                       stage_key, write_record)


def file_stage(root: Path, name: str, inputs: tuple, settings: dict, calls: list) -> Stage:
    out = root / f"{name}.txt"

    def run(resume: bool) -> str:
        calls.append((name, resume))
        upstream = [(root / f"{n}.txt").read_text() for n in inputs]
        out.write_text(json.dumps([settings, upstream]))
        return f"make {name}"

    def sha():
        import hashlib

        return hashlib.sha256(out.read_bytes()).hexdigest() if out.is_file() else None

    return Stage(name, inputs, settings, (out,), run, sha)


def chain(root: Path, calls: list, a=1, b=1, c=1) -> list[Stage]:
    # a -> b -> c, and d reads a only
    return [file_stage(root, "a", (), {"a": a}, calls), file_stage(root, "b", ("a",), {"b": b}, calls),
            file_stage(root, "c", ("b",), {"c": c}, calls), file_stage(root, "d", ("a",), {}, calls)]


def actions(outcomes) -> dict:
    return {o.name: o.action for o in outcomes}


def test_an_unchanged_pipeline_skips_every_stage(tmp_path):
    calls = []
    assert set(actions(run_stages(chain(tmp_path, calls), tmp_path / "rec", log=lambda s: None)).values()) == {FRESH}
    calls.clear()
    assert set(actions(run_stages(chain(tmp_path, calls), tmp_path / "rec", log=lambda s: None)).values()) == {SKIP}
    assert calls == []
    assert all(read_record(tmp_path / "rec", n).status == DONE for n in "abcd")


def test_a_changed_setting_reruns_its_stage_and_the_stages_that_read_it(tmp_path):
    calls = []
    run_stages(chain(tmp_path, calls), tmp_path / "rec", log=lambda s: None)
    before = read_record(tmp_path / "rec", "c").inputs["b"]
    got = actions(run_stages(chain(tmp_path, calls, b=2), tmp_path / "rec", log=lambda s: None))
    assert got == {"a": SKIP, "b": FRESH, "c": FRESH, "d": SKIP}
    assert read_record(tmp_path / "rec", "c").inputs["b"] != before   # c's key covers b's new output hash


def test_a_changed_first_input_reruns_everything_after_it(tmp_path):
    calls = []
    run_stages(chain(tmp_path, calls), tmp_path / "rec", log=lambda s: None)
    assert set(actions(run_stages(chain(tmp_path, calls, a=2), tmp_path / "rec", log=lambda s: None)).values()) == {FRESH}


def test_an_edited_output_reruns_the_stage(tmp_path):
    calls = []
    run_stages(chain(tmp_path, calls), tmp_path / "rec", log=lambda s: None)
    (tmp_path / "c.txt").write_text("edited by hand")
    got = actions(run_stages(chain(tmp_path, calls), tmp_path / "rec", log=lambda s: None))
    assert got == {"a": SKIP, "b": SKIP, "c": FRESH, "d": SKIP}
    assert (tmp_path / "c.txt").read_text() != "edited by hand"


def test_an_interrupted_stage_resumes_and_the_rest_runs(tmp_path):
    calls = []
    stages = chain(tmp_path, calls)
    run_stages(stages, tmp_path / "rec", log=lambda s: None)
    rec = read_record(tmp_path / "rec", "b")
    write_record(tmp_path / "rec", StageRecord("b", rec.key, RUNNING, rec.settings, rec.inputs))  # killed mid-way
    calls.clear()
    got = actions(run_stages(chain(tmp_path, calls), tmp_path / "rec", log=lambda s: None))
    assert got["b"] == RESUME and ("b", True) in calls and got["a"] == SKIP


def test_decide():
    key = stage_key("s", {"x": 1}, {"a": "h"})
    done = StageRecord("s", key, DONE, {"x": 1}, {"a": "h"}, "out")
    assert decide(done, key, "out") == SKIP
    assert decide(done, key, None) == FRESH                       # output deleted
    assert decide(done, stage_key("s", {"x": 2}, {"a": "h"}), "out") == FRESH
    assert decide(done, stage_key("s", {"x": 1}, {"a": "h2"}), "out") == FRESH
    assert decide(StageRecord("s", key, RUNNING, {}, {}), key, None) == RESUME
    assert decide(None, key, "out") == FRESH


def test_a_stage_reading_a_stage_not_before_it_is_named(tmp_path):
    import pytest

    with pytest.raises(ValueError, match="stage b reads z"):
        run_stages([file_stage(tmp_path, "b", ("z",), {}, [])], tmp_path / "rec", log=lambda s: None)
