"""`rgg research sweep`: every point plus the Diffuser baseline, a figure, and resuming from finished points."""
import json

from rgg_ros.cli.main import main


def test_sweep_writes_points_baseline_and_resumes(tiny_bundle_with_gap, tmp_path):
    out = tmp_path / "sweep"
    argv = ["research", "sweep", "--env", "maze2d-umaze", "--bundle", str(tiny_bundle_with_gap), "--lambdas", "0,1",
            "--budgets", "1,2", "--episodes", "2", "--n-steps", "2", "--out", str(out)]
    assert main(argv) == 0
    summary = json.loads((out / "sweep.json").read_text())
    assert len(summary["points"]) == 4 and summary["baseline"] is not None
    assert (out / "sweep.png").is_file() and (out / "diffuser-budget1.json").is_file()
    stamps = {p.name: p.stat().st_mtime_ns for p in out.glob("lambda*.json")}
    assert main(argv[:7] + ["0,1,2"] + argv[8:]) == 0   # one more lambda: only its points are new
    after = {p.name: p.stat().st_mtime_ns for p in out.glob("lambda*.json")}
    assert all(after[name] == t for name, t in stamps.items())
    assert set(after) - set(stamps) == {"lambda2-budget1.json", "lambda2-budget2.json"}
