"""`rgg reproduce hopper-medium --budget smoke`, end to end with the real commands: the table of
the three methods beside the paper's row; a second run skips every stage; a changed evaluation
setting reruns the evaluations and the table only."""
import json
import os
from dataclasses import replace

import pytest

from rgg_ros.cli.main import main
from rgg_ros.reproduce.paper import PAPER_SCORES
from rgg_ros.reproduce.records import DONE, FRESH, SKIP

STAGES = ("data", "diffuser", "value", "labels", "gap", "eval-diffuser", "eval-rgg", "eval-rgg+", "table")


def records(out) -> dict:
    return {name: (out / "stages" / f"{name}.json").read_text() for name in STAGES}


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    root = tmp_path_factory.mktemp("reproduce")
    cwd = os.getcwd()
    os.chdir(root)     # nothing may land in the checkout (runs/, data/)
    try:
        out = root / "out"
        rc = main(["reproduce", "hopper-medium", "--budget", "smoke", "--out", str(out), "--no-progress"])
        yield root, out, rc
    finally:
        os.chdir(cwd)


def test_the_smoke_run_prints_the_three_methods_beside_the_papers_row(smoke, capfd):
    root, out, rc = smoke
    assert rc == 0
    table = (out / "table.md").read_text()
    diffuser, rgg, rgg_plus = PAPER_SCORES["hopper-medium"]
    assert "| | Diffuser | RGG | RGG+ |" in table
    assert f"| paper | {diffuser:.1f} | {rgg:.1f} | {rgg_plus:.1f} |" in table
    assert "| ours (smoke) |" in table and "seeds 100-101" in table
    record = json.loads((out / "table.json").read_text())
    assert record["preset"] == "smoke" and record["episode_seeds"] == [100, 101]
    assert set(record["ours"]) == {"diffuser", "rgg", "rgg+"}
    assert all(r["episodes"] == 2 for r in record["ours"].values())
    for name in STAGES[:-1]:
        stage = json.loads(records(out)[name])
        assert stage["status"] == DONE and record["stages"][name]["output_sha256"] == stage["output_sha256"]
    assert sorted(p.name for p in root.iterdir()) == ["out"]


def test_a_second_run_skips_every_stage(smoke, capsys):
    root, out, _ = smoke
    before = records(out)
    stamps = {n: (out / "stages" / f"{n}.json").stat().st_mtime_ns for n in STAGES}
    assert main(["reproduce", "hopper-medium", "--budget", "smoke", "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert records(out) == before
    assert {n: (out / "stages" / f"{n}.json").stat().st_mtime_ns for n in STAGES} == stamps
    assert f"{len(STAGES)} stages, {len(STAGES)} up to date, 0 run" in printed
    assert "| ours (smoke) |" in printed          # the table is printed again from its file


def test_interrupted_labels_resume_by_chunk_and_an_unchanged_result_reruns_nothing_after_them(smoke):
    from rgg_ros.reproduce.budgets import SMOKE
    from rgg_ros.reproduce.pipeline import run_stages
    from rgg_ros.reproduce.records import RESUME, RUNNING, StageRecord, read_record, write_record
    from rgg_ros.reproduce.stages import Layout, locomotion_stages

    _, out, _ = smoke
    layout = Layout(out, "hopper-medium")
    chunks = sorted(layout.labels.glob("chunk_*.npz"))
    assert len(chunks) == -(-SMOKE.labels.plans // SMOKE.labels.chunk_size) > 1
    kept = {p.name: p.stat().st_mtime_ns for p in chunks[:-1]}
    chunks[-1].unlink()                                   # killed before its last chunk was written
    rec = read_record(layout.records, "labels")
    write_record(layout.records, StageRecord("labels", rec.key, RUNNING, rec.settings, rec.inputs))
    outcomes = run_stages(locomotion_stages("hopper-medium", SMOKE, out), layout.records, log=lambda s: None)
    acted = {o.name: o.action for o in outcomes}
    assert acted["labels"] == RESUME and chunks[-1].is_file()
    assert {p.name: p.stat().st_mtime_ns for p in chunks[:-1]} == kept          # finished chunks not redone
    assert read_record(layout.records, "labels").output_sha256 == rec.output_sha256   # the same labels again
    assert all(acted[n] == SKIP for n in STAGES if n != "labels")


def test_a_changed_evaluation_setting_reruns_the_evaluations_and_the_table_only(smoke):
    from rgg_ros.reproduce.budgets import SMOKE
    from rgg_ros.reproduce.pipeline import run_stages
    from rgg_ros.reproduce.stages import Layout, locomotion_stages

    _, out, _ = smoke
    before = {n: json.loads(t) for n, t in records(out).items()}
    budget = replace(SMOKE, eval=replace(SMOKE.eval, max_steps=SMOKE.eval.max_steps - 4))
    outcomes = run_stages(locomotion_stages("hopper-medium", budget, out), Layout(out, "hopper-medium").records,
                          log=lambda s: None)
    acted = {o.name: o.action for o in outcomes}
    assert acted == {**{n: SKIP for n in STAGES[:5]}, **{n: FRESH for n in STAGES[5:]}}
    after = {n: json.loads(t) for n, t in records(out).items()}
    assert all(after[n] == before[n] for n in STAGES[:5])
    assert all(after[n]["key"] != before[n]["key"] for n in STAGES[5:])
    steps = json.loads((out / "eval" / "rgg.json").read_text())["steps"]["mean"]
    assert steps <= budget.eval.max_steps


@pytest.mark.parametrize("env, family", [("maze2d-large", "maze2d"), ("kuka-stacking", "stacking")])
def test_a_family_not_covered_is_refused_by_name(env, family, tmp_path, capsys):
    assert main(["reproduce", env, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{env} is in the {family} family; rgg reproduce covers locomotion" in err
    assert not (tmp_path / "out").exists()
