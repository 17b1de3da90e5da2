"""`rgg label`, `rgg gaps` and `rgg eval` on 2 local Ray workers write what the serial run writes.

Compared: label chunk files byte for byte (and the manifest without its per-chunk seconds); gaps and
eval result JSON with their timing fields stripped (throughput; latency_ms), byte for byte otherwise.
"""
import json

import pytest

from rgg_ros.cli.main import main

TIMINGS = ("throughput", "latency_ms")


def strip_timings(obj):
    if isinstance(obj, dict):
        return {k: strip_timings(v) for k, v in obj.items() if k not in TIMINGS}
    if isinstance(obj, list):
        return [strip_timings(v) for v in obj]
    return obj


@pytest.fixture(scope="module")
def maze_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("scale-data")
    assert main(["data", "maze2d-umaze", "--steps", "2000", "--out", str(out), "--no-progress"]) == 0
    return out / "maze2d-umaze.npz"


def label(bundle, data, out, *extra):
    return main(["label", "--bundle", str(bundle), "--data", str(data), "--plans", "8", "--chunk-size", "2",
                 "--batch-size", "2", "--n-steps", "2", "--restore-steps", "2", "--gap-samples", "1",
                 "--seed", "3", "--out", str(out), "--no-progress", *extra])


def manifest_without_seconds(folder):
    m = json.loads((folder / "labels.json").read_text())
    for c in m["chunks"].values():
        c.pop("seconds")
    return m


def test_label_on_two_workers_writes_the_serial_chunks_and_resumes(tiny_bundle, maze_data, tmp_path, ray_local):
    assert label(tiny_bundle, maze_data, tmp_path / "serial") == 0
    assert label(tiny_bundle, maze_data, tmp_path / "ray", "--workers", "2") == 0
    serial = sorted((tmp_path / "serial").glob("chunk_*.npz"))
    assert [p.name for p in serial] == [f"chunk_{i:05d}.npz" for i in range(4)]
    for p in serial:
        assert (tmp_path / "ray" / p.name).read_bytes() == p.read_bytes()
    assert manifest_without_seconds(tmp_path / "ray") == manifest_without_seconds(tmp_path / "serial")
    assert list(manifest_without_seconds(tmp_path / "ray")["chunks"]) == ["0", "1", "2", "3"]
    # resumed on workers: finished chunks are skipped, the missing one is redone identically
    ray_dir = tmp_path / "ray"
    (ray_dir / "chunk_00002.npz").unlink()
    kept = {p.name: p.stat().st_mtime_ns for p in ray_dir.glob("chunk_*.npz")}
    assert label(tiny_bundle, maze_data, ray_dir, "--workers", "2") == 0
    assert {p.name: p.stat().st_mtime_ns for p in ray_dir.glob("chunk_*.npz") if p.name in kept} == kept
    assert (ray_dir / "chunk_00002.npz").read_bytes() == (tmp_path / "serial" / "chunk_00002.npz").read_bytes()


def test_gaps_on_two_workers_gives_the_serial_results(tiny_bundle, maze_data, tmp_path, ray_local):
    common = ["gaps", "--bundle", str(tiny_bundle), "--data", str(maze_data), "--plans", "6", "--plan-chunk", "2",
              "--plan-sampler", "ddim", "--plan-steps", "2", "--n-samples", "1", "--restore-steps", "2",
              "--n-real", "50", "--k", "2", "--n-boot", "10", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "serial.json")]) == 0
    assert main([*common, "--out", str(tmp_path / "ray.json"), "--workers", "2"]) == 0
    serial, ray = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("serial", "ray"))
    assert serial["n_plans"] == 6 and "score" in serial["plans"][0]
    assert json.dumps(strip_timings(ray)) == json.dumps(strip_timings(serial))


def test_eval_on_two_workers_gives_the_serial_results(tiny_bundle, tmp_path, ray_local):
    common = ["eval", "--env", "maze2d-umaze", "--bundle", str(tiny_bundle), "--planner", "diffuser",
              "--sampler", "ddim", "--n-steps", "2", "--episodes", "4", "--batch-size", "2", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "serial.json")]) == 0
    assert main([*common, "--out", str(tmp_path / "ray.json"), "--workers", "2"]) == 0
    serial, ray = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("serial", "ray"))
    assert [e["episode"] for e in ray["per_episode"]] == [0, 1, 2, 3]
    assert json.dumps(strip_timings(ray)) == json.dumps(strip_timings(serial))
