import numpy as np
import torch

from rgg_ros.guidance.gap_bundle import load_gap_predictor
from rgg_ros.guidance.labelling import LabelConfig, label_plans
from rgg_ros.guidance.restoration_gap import GapConfig
from rgg_ros.planner import Planner, SamplerConfig
from rgg_ros.training.train_gap_predictor import train_gap_predictor
from rgg_ros.training.trainer import TrainConfig
from sim_bridge.data.collect import collect_maze2d


def test_gap_predictor_training_fits_labels_and_writes_a_bundle_tied_to_its_model(tiny_bundle, tmp_path):
    planner = Planner.from_bundle(tiny_bundle, SamplerConfig("ddim", 2))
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
