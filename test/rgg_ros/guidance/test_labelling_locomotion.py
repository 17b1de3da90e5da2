"""Labels on a goal-less, value-guided domain: value-guided plans from dataset states, the
restoration gap over every dimension, the dynamic check's worst transition beside it."""
import numpy as np
import torch

from rgg_ros.guidance.labelling import LabelConfig, label_plans, load_labels
from rgg_ros.guidance.restoration_gap import GapConfig, reduce_samples
from rgg_ros.planner_factory import make_planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig, SelectionConfig
from rgg_ros.training.train_gap_predictor import train_gap_predictor
from rgg_ros.training.trainer import TrainConfig

CFG = LabelConfig(plans=8, chunk_size=4, batch_size=4, seed=2)


def value_guided(bundle):
    return make_planner(bundle, PlannerConfig(method="diffuser", sampler=SamplerConfig("ddim", 2),
                                              selection=SelectionConfig(n_samples=1)), gap_bundle=None)


def test_the_locomotion_gap_is_read_as_the_official_labels_and_fast_is_the_named_option(tiny_hopper_bundle,
                                                                                        in_hopper_data_dir):
    planner = value_guided(tiny_hopper_bundle)
    official = planner.domain.gap_config()
    assert (official.dims, official.distance, official.include_actions, official.t_hat) == ("all", "whole", False, 0.9)
    assert (official.n_samples, official.sampler, official.reduction, official.restore_guide) == (64, "ddpm", "min_sq",
                                                                                                  "planner")
    fast = planner.domain.gap_config("fast")
    assert (fast.include_actions, fast.n_samples, fast.reduction, fast.restore_guide) == (True, 16, "mean_l2", "none")
    assert planner.domain.ranking_gap_config() == fast
    import pytest
    with pytest.raises(ValueError, match="unknown gap reading 'paper'"):
        planner.domain.gap_config("paper")
    x0 = torch.zeros(2, 8, 14)
    moved = x0.clone().unsqueeze(1)
    moved[..., 0] = 1.0                      # only an action channel differs
    moved[..., 0, 5] = 2.0                   # and one observation at knot 0
    from rgg_ros.guidance.restoration_gap import plan_distances

    assert torch.allclose(plan_distances(x0, moved, fast, action_dim=3), torch.full((2, 1), (8 + 4) ** 0.5))
    # the official reading: observations only, min over samples of the squared distance
    assert torch.allclose(reduce_samples(plan_distances(x0, moved, official, action_dim=3), official.reduction),
                          torch.full((2,), 4.0))


def test_the_official_restoration_is_steered_by_the_planners_guide(tiny_hopper_bundle, in_hopper_data_dir):
    import pytest

    from rgg_ros.guidance.restoration_gap import restore_samples

    planner = value_guided(tiny_hopper_bundle)
    cfg = GapConfig(n_samples=2, sampler="ddpm", n_steps=None, dims="all", distance="whole", restore_guide="planner")
    x0 = torch.randn(2, 8, 14, generator=torch.Generator().manual_seed(0))
    cond = {0: x0[:, 0, 3:].clone()}
    guided = restore_samples(planner.diffusion, x0, cond, cfg, torch.Generator().manual_seed(1), guide=planner.guide)
    plain = restore_samples(planner.diffusion, x0, cond, GapConfig(n_samples=2, sampler="ddpm", n_steps=None),
                            torch.Generator().manual_seed(1))
    assert not torch.allclose(guided, plain)
    with pytest.raises(ValueError, match="restores with the planner's guide"):
        restore_samples(planner.diffusion, x0, cond, cfg, torch.Generator().manual_seed(1))


def test_locomotion_labels_are_value_guided_plans_from_dataset_states(tiny_hopper_bundle, in_hopper_data_dir, tmp_path):
    planner = value_guided(tiny_hopper_bundle)
    arrays = planner.domain.load_dataset(planner.domain.default_dataset())
    gap = GapConfig(n_samples=3, n_steps=2, dims="all", distance="whole", include_actions=True)
    manifest = label_plans(planner, arrays, "hash", tmp_path, CFG, gap, progress=False)
    labels, _ = load_labels(tmp_path)
    assert labels["plans"].shape == (8, 8, 14) and "goals" not in labels
    assert manifest["guidance"]["method"] == "diffuser" and manifest["guidance"]["value_bundle_sha256"]
    # every start is a recorded state, inpainted at knot 0 of its plan
    obs = arrays["observations"]
    assert all(np.isclose(obs, s, atol=1e-5).all(axis=1).any() for s in labels["starts"])
    world = planner.normalizer.unnormalize(labels["plans"])[..., 3:]
    np.testing.assert_allclose(world[:, 0], labels["starts"], atol=1e-4)
    # the stored restorations give the configured gap, and the official min reading from the same ones
    d = torch.from_numpy(labels["gap_distances"])
    assert d.shape == (8, 3)
    np.testing.assert_allclose(reduce_samples(d, "mean_l2").numpy(), labels["gaps"], rtol=1e-5)
    # the dynamic check's worst transition of every plan (the domain measures it)
    assert labels["worst_errors"].shape == (8,) and np.all(labels["worst_errors"] >= 0)


def test_a_gap_predictor_trains_on_locomotion_labels_with_the_start_reinpainted(tiny_hopper_bundle, in_hopper_data_dir,
                                                                                tmp_path):
    planner = value_guided(tiny_hopper_bundle)
    arrays = planner.domain.load_dataset(planner.domain.default_dataset())
    gap = GapConfig(n_samples=2, n_steps=2, dims="all", distance="whole", include_actions=True)
    label_plans(planner, arrays, "hash", tmp_path / "labels", LabelConfig(plans=40, chunk_size=20, batch_size=20), gap,
                progress=False)
    cfg = TrainConfig(steps=60, batch_size=8, learning_rate=3e-3, checkpoint_every=60, ema_start=1000)
    result, bundle, metrics = train_gap_predictor(planner, tmp_path / "labels", cfg, tmp_path / "run",
                                                  tmp_path / "tiny-hopper-gap", progress=False)
    assert result.finished and bundle is not None
    assert "holdout_error_spearman" in metrics and -1 <= metrics["holdout_error_spearman"] <= 1
