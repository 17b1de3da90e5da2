"""scripts/premise_curve.py reads a curve's points in training order and draws several datasets."""
import json
from pathlib import Path


def _run(folder: Path, method: str, scores: dict[int, float]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    per = [{"seed": s, "score": v} for s, v in scores.items()]
    (folder / f"{method}.json").write_text(json.dumps({"score": {"mean": sum(scores.values()) / len(scores), "se": 1.0},
                                                       "per_episode": per}))


def test_points_are_ordered_by_steps_and_gains_are_paired(tmp_path, load_script):
    curve = load_script("premise_curve")
    _run(tmp_path / "hop" / "156k", "diffuser", {100: 70.0, 101: 60.0})
    _run(tmp_path / "hop" / "156k", "rgg+", {100: 75.0, 101: 61.0, 102: 99.0})   # 102 has no partner
    _run(tmp_path / "hop" / "39k", "diffuser", {100: 50.0, 101: 40.0})
    points = curve.read_curve(tmp_path / "hop")
    assert [p["point"] for p in points] == ["39k", "156k"]         # not "156k" < "39k" as text
    mean, se, n = points[1]["rggplus_minus_diffuser"]
    assert (mean, n) == (3.0, 2) and se > 0
    assert points[0]["rggplus_minus_diffuser"] is None


def test_the_figure_draws_datasets_with_missing_readings(tmp_path, load_script):
    curve = load_script("premise_curve")
    _run(tmp_path / "a" / "42k", "diffuser", {100: 10.0, 101: 12.0})
    _run(tmp_path / "b" / "39k", "diffuser", {100: 50.0, 101: 40.0})
    _run(tmp_path / "b" / "39k", "rgg", {100: 52.0, 101: 45.0})
    curves = {name: curve.read_curve(tmp_path / name) for name in ("a", "b")}
    png = curve.draw_curves(curves, tmp_path / "img" / "curve.png")
    assert png.stat().st_size > 10_000
