import json
import pytest
import numpy as np
import torch

from rgg_ros.guidance.gap_bundle import load_gap_predictor
from rgg_ros.guidance.labelling import LabelConfig, label_plans
from rgg_ros.guidance.restoration_gap import GapConfig
from rgg_ros.planner import SamplerConfig
from rgg_ros.planner_factory import load_planner
from rgg_ros.training.train_gap_predictor import train_gap_predictor
from rgg_ros.training.trainer import TrainConfig
from sim_bridge.data.collect import collect_maze2d


def test_gap_predictor_training_fits_labels_and_writes_a_bundle_tied_to_its_model(tiny_bundle, tmp_path):
    planner = load_planner(tiny_bundle, SamplerConfig("ddim", 2))
    arrays, _, _ = collect_maze2d("maze2d-umaze", 1500, seed=0, progress=False)
    label_plans(planner, arrays, "hash", tmp_path / "labels", LabelConfig(plans=80, chunk_size=40, batch_size=40),
                GapConfig(n_samples=2, n_steps=2), progress=False)
    cfg = TrainConfig(steps=300, batch_size=16, learning_rate=3e-3, checkpoint_every=150, ema_start=1000)
    result, bundle, metrics = train_gap_predictor(planner, tmp_path / "labels", cfg, tmp_path / "run",
                                                  tmp_path / "tiny-gap", progress=False)
    assert result.finished and bundle is not None
    assert result.losses[-1] < result.losses[0]
    predictor, _ = load_gap_predictor(bundle, planner)
    # the frozen feature extractor is the diffusion model's own down path
    for a, b in zip(predictor.downs.parameters(), planner.diffusion.model.downs.parameters()):
        torch.testing.assert_close(a, b)
    assert {"holdout_mse", "holdout_spearman"} <= set(metrics)
    assert np.isfinite(metrics["holdout_mse"])


def test_task_relative_targets_and_task_holdout(tiny_bundle, tmp_path):
    from rgg_ros.training.train_gap_predictor import holdout_split, task_relative

    np.testing.assert_allclose(task_relative(np.array([1.0, 3.0, 5.0, 5.0]), np.array([0, 0, 1, 1])),
                               [-1.0, 1.0, 0.0, 0.0])
    task = np.repeat(np.arange(40), 4)
    held, train = holdout_split(len(task), task, seed=0)
    assert len(held) == 8 and not set(task[held]) & set(task[train])   # whole tasks held out

    planner = load_planner(tiny_bundle, SamplerConfig("ddim", 2))
    arrays, _, _ = collect_maze2d("maze2d-umaze", 1500, seed=0, progress=False)
    cfg = TrainConfig(steps=20, batch_size=8, checkpoint_every=20, ema_start=1000)
    label_plans(planner, arrays, "hash", tmp_path / "one", LabelConfig(plans=40, chunk_size=40, batch_size=40),
                GapConfig(n_samples=2, n_steps=2), progress=False)
    with pytest.raises(ValueError, match="several candidates per task"):
        train_gap_predictor(planner, tmp_path / "one", cfg, tmp_path / "r1", None, progress=False,
                            target="task_relative")
    label_plans(planner, arrays, "hash", tmp_path / "four",
                LabelConfig(plans=160, chunk_size=80, batch_size=80, candidates_per_task=4),
                GapConfig(n_samples=2, n_steps=2), progress=False)
    result, bundle, metrics = train_gap_predictor(planner, tmp_path / "four", cfg, tmp_path / "r4",
                                                  tmp_path / "rel-gap", progress=False, target="task_relative")
    assert result.finished and bundle is not None and metrics["holdout_plans"] == 8
    # the command passes the target through and the bundle records it
    from rgg_ros.cli.main import main

    assert main(["train", "gap-predictor", "--bundle", str(tiny_bundle), "--labels", str(tmp_path / "four"),
                 "--target", "task_relative", "--steps", "10", "--batch-size", "8", "--checkpoint-every", "10",
                 "--run-dir", str(tmp_path / "r5"), "--bundle-out", str(tmp_path / "cli-gap"), "--no-progress"]) == 0
    assert json.loads((tmp_path / "cli-gap" / "config.json").read_text())["training"]["target"] == "task_relative"


def test_low_t_fraction_draws_that_share_of_the_batch_from_the_lowest_eighth():
    from rgg_ros.training.train_gap_predictor import training_timesteps

    gen = torch.Generator().manual_seed(0)
    t = training_timesteps(4000, 64, 0.5, torch.device("cpu"), gen)
    assert t[:2000].max() < 8 and t[2000:].max() > 8          # low half, then the paper's uniform t
    assert training_timesteps(4000, 64, 0.0, torch.device("cpu"), gen).max() > 8
    with pytest.raises(ValueError, match="low_t_fraction"):
        train_gap_predictor(None, "unused", TrainConfig(steps=1), "unused", None, low_t_fraction=1.5)


def test_train_backbone_fine_tunes_the_copied_down_path_only(tiny_bundle, tmp_path):
    from rgg_ros.guidance.gap_predictor import GapPredictorConfig

    planner = load_planner(tiny_bundle, SamplerConfig("ddim", 2))
    before = [p.clone() for p in planner.diffusion.model.downs.parameters()]
    arrays, _, _ = collect_maze2d("maze2d-umaze", 1500, seed=0, progress=False)
    label_plans(planner, arrays, "hash", tmp_path / "labels", LabelConfig(plans=40, chunk_size=40, batch_size=40),
                GapConfig(n_samples=2, n_steps=2), progress=False)
    cfg = TrainConfig(steps=20, batch_size=8, learning_rate=3e-3, checkpoint_every=20, ema_start=0, ema_every=1)
    _, bundle, _ = train_gap_predictor(planner, tmp_path / "labels", cfg, tmp_path / "run", tmp_path / "bb-gap",
                                       GapPredictorConfig(train_backbone=True), progress=False, low_t_fraction=0.5)
    predictor, _ = load_gap_predictor(bundle, planner)
    moved = [not torch.equal(a, b) for a, b in zip(predictor.downs.parameters(), planner.diffusion.model.downs.parameters())]
    assert any(moved)                                          # the copy was trained and saved
    for a, b in zip(planner.diffusion.model.downs.parameters(), before):
        torch.testing.assert_close(a, b)                      # the planner's own weights never change
    training = json.loads((tmp_path / "bb-gap" / "config.json").read_text())["training"]
    assert training["low_t_fraction"] == 0.5 and training["gap_predictor"]["train_backbone"] is True


def test_crossing_target_regresses_the_wall_crossing_label(tiny_bundle, tmp_path, monkeypatch):
    import rgg_ros.training.train_gap_predictor as tgp

    planner = load_planner(tiny_bundle, SamplerConfig("ddim", 2))
    arrays, _, _ = collect_maze2d("maze2d-umaze", 1500, seed=0, progress=False)
    label_plans(planner, arrays, "hash", tmp_path / "labels", LabelConfig(plans=40, chunk_size=40, batch_size=40),
                GapConfig(n_samples=2, n_steps=2), progress=False)
    seen = {}
    real_load = tgp.load_label_sets

    def spy(dirs):
        labels, manifests = real_load(dirs)
        labels["artifacts"][:] = np.arange(len(labels["artifacts"])) < 7   # a known mix of crossings
        seen["labels"] = labels
        return labels, manifests

    monkeypatch.setattr(tgp, "load_label_sets", spy)
    cfg = TrainConfig(steps=4, batch_size=8, checkpoint_every=4, ema_start=1000)
    tgp.train_gap_predictor(planner, tmp_path / "labels", cfg, tmp_path / "run", None, progress=False, target="crossing")
    np.testing.assert_array_equal(seen["labels"]["gaps"], seen["labels"]["artifacts"].astype(np.float32))


def test_log_gap_target_regresses_log_one_plus_the_gap_and_the_bundle_says_so(tiny_bundle, tmp_path, monkeypatch):
    import rgg_ros.training.train_gap_predictor as tgp

    planner = load_planner(tiny_bundle, SamplerConfig("ddim", 2))
    arrays, _, _ = collect_maze2d("maze2d-umaze", 1500, seed=0, progress=False)
    label_plans(planner, arrays, "hash", tmp_path / "labels", LabelConfig(plans=40, chunk_size=40, batch_size=40),
                GapConfig(n_samples=2, n_steps=2), progress=False)
    seen, real_load = {}, tgp.load_label_sets
    heavy_tailed = np.geomspace(0.1, 600.0, 40).astype(np.float32)

    def spy(dirs):
        labels, manifests = real_load(dirs)
        labels["gaps"][:] = heavy_tailed
        seen["labels"] = labels
        return labels, manifests

    monkeypatch.setattr(tgp, "load_label_sets", spy)
    cfg = TrainConfig(steps=4, batch_size=8, checkpoint_every=4, ema_start=1000)
    _, bundle, _ = tgp.train_gap_predictor(planner, tmp_path / "labels", cfg, tmp_path / "run", tmp_path / "log-gap",
                                           progress=False, target="log_gap")
    np.testing.assert_allclose(seen["labels"]["gaps"], np.log1p(heavy_tailed), rtol=1e-6)
    assert json.loads((bundle / "config.json").read_text())["training"]["target"] == "log_gap"
    with pytest.raises(ValueError, match="gaps >= 0"):
        tgp.log_gap(np.array([0.5, -1e-3]))
