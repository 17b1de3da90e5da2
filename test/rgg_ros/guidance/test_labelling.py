import numpy as np
import pytest

from rgg_ros.guidance.labelling import LabelConfig, chunk_path, label_plans, load_label_sets, load_labels
from rgg_ros.guidance.restoration_gap import GapConfig
from rgg_ros.planner import SamplerConfig
from rgg_ros.planner_factory import load_planner
from sim_bridge.data.collect import collect_maze2d


@pytest.fixture(scope="module")
def setup(tiny_bundle):
    planner = load_planner(tiny_bundle, SamplerConfig("ddim", 2))
    arrays, _, _ = collect_maze2d("maze2d-umaze", 1500, seed=0, progress=False)
    return planner, arrays


GAP = GapConfig(n_samples=2, n_steps=2)
CFG = LabelConfig(plans=12, chunk_size=4, batch_size=4, seed=1)


def test_labelling_writes_chunks_and_a_rerun_redoes_only_missing_ones(setup, tmp_path):
    planner, arrays = setup
    label_plans(planner, arrays, "hash", tmp_path, CFG, GAP, progress=False)
    paths = [chunk_path(tmp_path, i) for i in range(3)]
    assert all(p.is_file() for p in paths)
    before = {p: p.read_bytes() for p in paths}
    mtime0 = paths[0].stat().st_mtime_ns
    paths[1].unlink()  # as if the run had been killed while writing chunk 1
    (tmp_path / "chunk_00001.npz.tmp").write_bytes(b"half a chunk")
    label_plans(planner, arrays, "hash", tmp_path, CFG, GAP, progress=False)
    assert paths[0].stat().st_mtime_ns == mtime0          # finished chunks are skipped
    assert paths[1].read_bytes() == before[paths[1]]        # the redone chunk is the same
    labels, manifest = load_labels(tmp_path)
    assert labels["plans"].shape == (12, planner.config.knots, 4)
    assert labels["gaps"].shape == (12,) and np.all(labels["gaps"] > 0)
    assert manifest["bundle_sha256"] == planner.bundle_id


def test_a_larger_run_extends_a_finished_one_with_the_same_chunks(setup, tmp_path):
    planner, arrays = setup
    small, large = LabelConfig(plans=4, chunk_size=4, batch_size=4, seed=1), CFG
    label_plans(planner, arrays, "hash", tmp_path / "grown", small, GAP, progress=False)
    first = chunk_path(tmp_path / "grown", 0).read_bytes()
    manifest = label_plans(planner, arrays, "hash", tmp_path / "grown", large, GAP, progress=False)
    label_plans(planner, arrays, "hash", tmp_path / "direct", large, GAP, progress=False)
    assert chunk_path(tmp_path / "grown", 0).read_bytes() == first
    assert manifest["label_config"]["plans"] == 12 and len(manifest["chunks"]) == 3
    grown, _ = load_labels(tmp_path / "grown")
    direct, _ = load_labels(tmp_path / "direct")
    assert np.array_equal(grown["plans"], direct["plans"]) and np.array_equal(grown["gaps"], direct["gaps"])


def test_labels_from_other_settings_are_refused(setup, tmp_path):
    planner, arrays = setup
    label_plans(planner, arrays, "hash", tmp_path, CFG, GAP, progress=False)
    with pytest.raises(ValueError, match="another gap_config"):
        label_plans(planner, arrays, "hash", tmp_path, CFG, GapConfig(n_samples=3, n_steps=2), progress=False)


def test_a_damaged_chunk_is_named(setup, tmp_path):
    planner, arrays = setup
    label_plans(planner, arrays, "hash", tmp_path, LabelConfig(plans=4, chunk_size=4, batch_size=4), GAP,
                progress=False)
    chunk_path(tmp_path, 0).write_bytes(b"garbage")
    with pytest.raises(ValueError, match="chunk_00000.npz: unreadable label chunk"):
        load_labels(tmp_path)


def test_candidates_per_task_share_start_and_goal(setup, tmp_path):
    planner, arrays = setup
    cfg = LabelConfig(plans=12, chunk_size=6, batch_size=6, seed=1, candidates_per_task=3)
    label_plans(planner, arrays, "hash", tmp_path, cfg, GAP, progress=False)
    labels, manifest = load_labels(tmp_path)
    assert labels["task"].tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]
    first = labels["task"] == 0
    assert np.all(labels["starts"][first] == labels["starts"][0]) and np.all(labels["goals"][first] == labels["goals"][0])
    assert not np.allclose(labels["plans"][0], labels["plans"][1])  # different samples of one task
    assert manifest["label_config"]["candidates_per_task"] == 3
    with pytest.raises(ValueError, match="divide chunk_size"):
        LabelConfig(chunk_size=5, candidates_per_task=2)


def test_one_candidate_per_task_reproduces_the_paper_pairs(setup, tmp_path):
    # the task layout must not change how one-plan-per-pair chunks are drawn
    planner, arrays = setup
    label_plans(planner, arrays, "hash", tmp_path, CFG, GAP, progress=False)
    labels, _ = load_labels(tmp_path)
    assert len(np.unique(labels["task"])) == 12
    rng = np.random.default_rng([CFG.seed, 0])
    obs = arrays["observations"]
    np.testing.assert_allclose(labels["starts"][:4], obs[rng.integers(0, len(obs), 4)], rtol=1e-6)


def test_guided_labels_record_their_guidance_and_join_unguided_ones(tiny_bundle_with_gap, setup, tmp_path):
    from rgg_ros.planner_factory import make_planner

    _, arrays = setup
    from rgg_ros.planner_config import GuidanceConfig, PlannerConfig

    guided = make_planner(tiny_bundle_with_gap, PlannerConfig(method="rgg", sampler=SamplerConfig("ddim", 2),
                                                              guidance=GuidanceConfig(alpha=50.0)))
    unguided = load_planner(tiny_bundle_with_gap, SamplerConfig("ddim", 2))
    cfg = LabelConfig(plans=4, chunk_size=4, batch_size=4, seed=1)
    plain = label_plans(unguided, arrays, "hash", tmp_path / "plain", cfg, GAP, progress=False)
    steered = label_plans(guided, arrays, "hash", tmp_path / "guided", cfg, GAP, progress=False)
    assert plain["guidance"] is None
    assert steered["guidance"]["alpha"] == 50.0 and steered["guidance"]["gap_bundle_sha256"] == guided.gap_bundle_id
    a, _ = load_labels(tmp_path / "plain")
    b, _ = load_labels(tmp_path / "guided")
    assert not np.allclose(a["plans"], b["plans"])              # the same noise, steered elsewhere
    assert np.array_equal(a["starts"], b["starts"])              # for the same tasks
    joined, manifests = load_label_sets([tmp_path / "plain", tmp_path / "guided"])
    assert joined["source"].tolist() == [0] * 4 + [1] * 4 and len(manifests) == 2
    assert len(np.unique(joined["task"])) == 8                   # task ids kept apart across folders
    with pytest.raises(ValueError, match="another guidance"):
        label_plans(unguided, arrays, "hash", tmp_path / "guided", cfg, GAP, progress=False)
    label_plans(unguided, arrays, "hash", tmp_path / "other", cfg, GapConfig(n_samples=3, n_steps=2), progress=False)
    with pytest.raises(ValueError, match="another gap_config"):
        load_label_sets([tmp_path / "plain", tmp_path / "other"])
