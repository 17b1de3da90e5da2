"""``rgg gaps`` and the gap studies (``rgg research gap-threshold``, ``gap-options``) end to end on the tiny
random-weight bundle and a dataset of a few hundred steps."""
import json

import numpy as np
import pytest

from rgg_ros.cli.main import main
from rgg_ros.guidance.restoration_gap import proposition1

PLANS = 12


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    from sim_bridge.data.collect import collect_maze2d
    from sim_bridge.data.dataset_io import save_dataset

    arrays, _, params = collect_maze2d("maze2d-umaze", 800, seed=0, progress=False)
    return save_dataset(tmp_path_factory.mktemp("data"), "umaze-tiny", arrays, params)


@pytest.fixture(scope="module")
def detected(tiny_bundle, tiny_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("gaps")
    argv = ["gaps", "--bundle", str(tiny_bundle), "--data", str(tiny_dataset), "--plans", str(PLANS),
            "--seed", "3", "--out", str(out / "gaps.json"), "--save-plans", str(out / "plans.npz"),
            "--n-samples", "2", "--restore-steps", "3", "--n-real", "200", "--n-boot", "50", "--no-progress"]
    assert main(argv) == 0
    return out


def common(bundle, data):
    return ["--bundle", str(bundle), "--data", str(data), "--n-real", "200", "--n-boot", "20", "--no-progress"]


def test_detect_writes_one_record_per_plan_the_aurocs_and_the_figures(detected):
    res = json.loads((detected / "gaps.json").read_text())
    assert res["n_plans"] == len(res["plans"]) == PLANS
    for rec in res["plans"]:
        for key in ("restoration_gap", "artifact", "realism", "rarity", "knn_distance", "score", "wall_contact"):
            assert key in rec
        assert rec["restoration_gap"] > 0 and rec["artifact"] == (rec["wall_crossings"] > 0)
    assert set(res["auroc"]) == {"restoration_gap", "realism", "rarity", "knn_distance", "path_cells"}
    assert res["throughput"]["restoration_gap_plans_per_s"] > 0 and res["throughput"]["planning_plans_per_s"] > 0
    assert len(res["top_k"]["k_percent"]) == len(res["top_k"]["restoration_gap"]) == 10
    # keeping every plan (K = 100) scores the mean of all plans, whatever the metric
    assert res["top_k"]["rarity"][-1] == pytest.approx(res["execution"]["score_mean"])
    assert res["gap_config"]["n_samples"] == 2
    for png in ("gaps_densities.png", "gaps_top_k.png", "gaps_examples.png"):
        assert (detected / png).stat().st_size > 0
    with np.load(detected / "plans.npz") as f:
        assert f["normalized"].shape[0] == f["world"].shape[0] == PLANS
        np.testing.assert_allclose(f["restoration_gap"], [r["restoration_gap"] for r in res["plans"]])


@pytest.fixture(scope="module")
def mixed_plans(detected):
    # random weights make every plan an artifact; relabel half as normal to exercise both classes
    with np.load(detected / "plans.npz") as f:
        arrays = {k: f[k] for k in f.files}
    arrays["wall_crossings"][: PLANS // 2] = False
    path = detected / "mixed.npz"
    np.savez(path, **arrays)
    return path


def test_threshold_reports_proposition1_and_its_empirical_errors(tiny_bundle, tiny_dataset, mixed_plans, detected):
    out = detected / "threshold.json"
    argv = ["research", "gap-threshold", *common(tiny_bundle, tiny_dataset), "--from-plans", str(mixed_plans),
            "--n-samples", "2", "--delta", "0.1", "--dims", "all", "--out", str(out)]
    assert main(argv) == 0
    res = json.loads(out.read_text())
    assert res["b"] == pytest.approx(proposition1(res["d"], res["sigma_t_hat"], res["C"], 0.1)[0])
    assert res["d"] == (8 - 2) * 4  # 8 knots, start and goal fixed, 4 dims
    assert res["n_calibration"] == PLANS // 4 and res["n_test"] == PLANS - PLANS // 4
    e = res["errors_at_b"]
    assert e["n_normal"] == PLANS // 4 and e["n_artifact"] == PLANS // 2
    assert 0.0 <= e["type_I"] <= 1.0 and 0.0 <= e["type_II"] <= 1.0


def test_select_ranks_every_option_combination(tiny_bundle, tiny_dataset, mixed_plans, detected):
    out = detected / "select.json"
    argv = ["research", "gap-options", *common(tiny_bundle, tiny_dataset), "--from-plans", str(mixed_plans),
            "--t-hats", "0.9", "--restore-samplers", "ddim:2,ddpm", "--sample-counts", "1,2", "--out", str(out),
            "--save-plans", str(detected / "resaved.npz")]
    assert main(argv) == 0
    res = json.loads(out.read_text())
    with np.load(detected / "resaved.npz") as f, np.load(mixed_plans) as g:
        assert np.array_equal(f["normalized"], g["normalized"]) and f["artifact"].sum() == PLANS // 2
    # 2 samplers x (2 dims x 2 distances x 2 units) x 2 sample counts x 2 reductions
    assert len(res["rows"]) == 2 * 12 * 2 * 3
    values = [r["auroc"]["value"] for r in res["rows"]]
    assert values == sorted(values, reverse=True)
    for r in res["rows"]:
        if r["sampler"] == "ddpm":
            assert r["spearman_vs_ddpm"] == pytest.approx(1.0)
    # realism, rarity, k-NN distance x 2 feature spaces, and the path length for reference
    assert len(res["baselines"]) == 7 and "path_cells" in res["baselines"]


def test_bad_restore_sampler_specs_are_refused(tiny_bundle, tiny_dataset, mixed_plans, tmp_path, capsys):
    argv = ["research", "gap-options", *common(tiny_bundle, tiny_dataset), "--from-plans", str(mixed_plans),
            "--restore-samplers", "ddpm:4", "--out", str(tmp_path / "s.json")]
    assert main(argv) == 2
    assert "bad restore sampler" in capsys.readouterr().err
