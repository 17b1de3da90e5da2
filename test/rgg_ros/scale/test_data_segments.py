"""`rgg data --chunk-steps K`: the same arrays serially and on 2 Ray workers; one segment is the
unsegmented dataset byte for byte."""
import json

import numpy as np

from rgg_ros.cli.main import main
from sim_bridge.controllers.mlp_policy import MlpPolicyConfig, save_policy


def sidecar(folder, name):
    return json.loads((folder / f"{name}.json").read_text())


def test_maze2d_segments_on_two_workers_and_one_segment_is_the_plain_dataset(tmp_path, ray_local):
    base = ["data", "maze2d-umaze", "--steps", "1200", "--no-progress"]
    assert main([*base, "--out", str(tmp_path / "plain")]) == 0
    assert main([*base, "--chunk-steps", "1200", "--out", str(tmp_path / "one")]) == 0
    assert main([*base, "--chunk-steps", "400", "--out", str(tmp_path / "serial")]) == 0
    assert main([*base, "--chunk-steps", "400", "--workers", "2", "--out", str(tmp_path / "ray")]) == 0
    plain, one, serial, ray = (sidecar(tmp_path / n, "maze2d-umaze") for n in ("plain", "one", "serial", "ray"))
    assert one["content_sha256"] == plain["content_sha256"]
    assert ray["content_sha256"] == serial["content_sha256"] != plain["content_sha256"]
    assert serial["params"]["chunk_steps"] == 400 and serial["shapes"]["observations"] == [1200, 4]
    with np.load(tmp_path / "ray" / "maze2d-umaze.npz") as f:
        assert f["timeouts"][[399, 799, 1199]].all()       # no episode crosses a segment


def test_locomotion_segments_on_two_workers(tmp_path, ray_local):
    cfg = MlpPolicyConfig(env="hopper", observation_dim=11, action_dim=3, hidden_sizes=(8,),
                          action_low=(-1.0,) * 3, action_high=(1.0,) * 3)
    rng = np.random.default_rng(0)
    save_policy(tmp_path / "policies" / "hopper-medium", cfg,
                {k: rng.normal(0, 0.3, s).astype(np.float32) for k, s in cfg.tensor_shapes().items()})
    base = ["data", "hopper-medium", "--steps", "150", "--policies", str(tmp_path / "policies"), "--no-progress",
            "--chunk-steps", "50"]
    assert main([*base, "--out", str(tmp_path / "serial")]) == 0
    assert main([*base, "--workers", "2", "--out", str(tmp_path / "ray")]) == 0
    serial, ray = (sidecar(tmp_path / n, "hopper-medium") for n in ("serial", "ray"))
    assert ray["content_sha256"] == serial["content_sha256"] and serial["shapes"]["observations"] == [150, 11]
    for s in (serial, ray):
        s["params"]["collection"]["medium"].pop("steps_per_second")
    assert ray["params"] == serial["params"]


def test_stacking_chunks_on_two_workers_give_the_serial_dataset(tmp_path, ray_local):
    base = ["data", "kuka-stacking", "--demos", "3", "--chunk-demos", "1", "--no-progress"]
    assert main([*base, "--out", str(tmp_path / "serial")]) == 0
    assert main([*base, "--workers", "2", "--out", str(tmp_path / "ray")]) == 0
    serial, ray = (sidecar(tmp_path / n, "kuka-stacking") for n in ("serial", "ray"))
    assert ray["content_sha256"] == serial["content_sha256"] and serial["shapes"]["observations"] == [3 * 384, 39]
