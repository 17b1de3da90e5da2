"""Selection by realism / rarity: the appendix baselines that rank unguided samples."""
import numpy as np
import pytest
import torch

from rgg_ros.guidance.ranking import QualityRanker
from rgg_ros.guidance.sample_quality import QualityConfig, RealManifold, window_features
from rgg_ros.planner_factory import make_planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig
from sim_bridge.data.collect import collect_maze2d
from sim_bridge.data.dataset_io import save_dataset


def _manifold(n_real=200):
    gen = torch.Generator().manual_seed(0)
    real = 0.05 * torch.randn(n_real, 4, 2, generator=gen)  # a tight cluster around 0
    cfg = QualityConfig(k=3, n_real=n_real, features="positions")
    return RealManifold(window_features(torch.cat([real, torch.zeros(n_real, 4, 2)], -1), "positions"), cfg)


@pytest.mark.parametrize("score", ["realism", "rarity", "knn"])
def test_ranker_prefers_the_candidate_on_the_real_manifold(score):
    ranker = QualityRanker(_manifold(), score)
    candidates = torch.zeros(3, 4, 4)
    candidates[0, :, :2] = 0.8   # far off the cluster
    candidates[2, :, :2] = 0.3   # off too
    badness = ranker.badness(candidates)
    assert badness.shape == (3,)
    assert int(np.argmin(badness)) == 1
    assert badness[0] > badness[1]


def test_unknown_ranking_score_is_refused():
    with pytest.raises(ValueError, match="unknown ranking score"):
        QualityRanker(_manifold(), "lof")


def test_ranking_planner_keeps_the_best_ranked_candidate(tiny_bundle, tmp_path):
    arrays, _, params = collect_maze2d("maze2d-umaze", 2000, seed=0, progress=False)
    data = save_dataset(tmp_path, "maze2d-umaze", arrays, params)
    planner = make_planner(tiny_bundle, PlannerConfig(method="rarity", sampler=SamplerConfig("ddim", 2)), data=data)
    assert planner.method == "rarity" and planner.guide is None
    plan = planner.plan([-1.0, 1.0, 0, 0], [1.0, -1.0], seed=3, n_samples=5, keep_candidates=True)
    # the kept plan is the candidate with the lowest rarity among the five
    norm = torch.from_numpy(planner.normalizer.normalize(plan.candidates.astype(np.float32)))
    best = int(np.argmin(planner.selection.ranker.badness(norm)))
    np.testing.assert_allclose(plan.states, plan.candidates[best], atol=1e-5)


def test_gap_rank_planner_keeps_the_lowest_measured_gap(tiny_bundle):
    from rgg_ros.guidance.restoration_gap import GapConfig, restoration_gap
    from rgg_ros.diffuser_model import inpainting_conditions

    planner = make_planner(tiny_bundle, PlannerConfig(method="gap-rank", sampler=SamplerConfig("ddim", 2)))
    assert planner.selection.ranker.score == "gap-rank" and planner.guide is None
    plan = planner.plan([-1.0, 1.0, 0, 0], [1.0, -1.0], seed=2, n_samples=4, keep_candidates=True)
    x = torch.from_numpy(planner.normalizer.normalize(plan.candidates.astype(np.float32)))
    gaps = restoration_gap(planner.diffusion, x, inpainting_conditions(x), GapConfig(), torch.Generator().manual_seed(0))
    np.testing.assert_allclose(planner.selection.ranker.badness(x), gaps.numpy(), rtol=1e-5)
    np.testing.assert_allclose(plan.states, plan.candidates[int(gaps.argmin())], atol=1e-5)


def test_batch_gap_planner_keeps_the_candidate_closest_to_the_others(tiny_bundle):
    planner = make_planner(tiny_bundle, PlannerConfig(method="batch-gap", sampler=SamplerConfig("ddim", 2)))
    assert planner.selection.ranker.score == "batch-gap" and planner.guide is None
    plans = planner.plan_batch([[-1.0, 1.0, 0, 0], [1.0, 1.0, 0, 0]], [[1.0, -1.0], [-1.0, -1.0]], seed=2,
                               n_samples=4, keep_candidates=True)
    for plan in plans:  # each task ranked among its own four candidates only
        x = torch.from_numpy(planner.normalizer.normalize(plan.candidates.astype(np.float32)))
        badness = planner.selection.ranker.badness(x, 4)
        np.testing.assert_allclose(plan.states, plan.candidates[int(np.argmin(badness))], atol=1e-5)
    with pytest.raises(ValueError, match="groups of >= 2"):
        planner.selection.ranker.badness(x, 3)


def test_realism_ranks_a_locomotion_plan_by_its_observations(tiny_hopper_bundle, tiny_hopper_data):
    # the real windows hold [action, observation] rows as the model plans them; the manifold and the
    # candidates are both read on the observations, so a locomotion planner can rank by realism
    data = tiny_hopper_data / "data" / "hopper-medium.npz"
    planner = make_planner(tiny_hopper_bundle, PlannerConfig(method="realism", sampler=SamplerConfig("ddim", 2)),
                           data=data)
    obs = np.load(data)["observations"][0]
    plan = planner.plan(obs, seed=1, n_samples=3, keep_candidates=True)
    norm = torch.from_numpy(planner.normalizer.normalize(plan.candidates.astype(np.float32)))
    badness = planner.selection.ranker.badness(norm)
    assert badness.shape == (3,) and np.isfinite(badness).all()
    assert planner.selection.ranker.manifold.real.shape[1] == plan.candidates.shape[1] * 11
