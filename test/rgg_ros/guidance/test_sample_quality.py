"""Realism, rarity, AUROC and its bootstrap interval, checked against values computed by hand."""
import numpy as np
import pytest
import torch

from rgg_ros.guidance.sample_quality import (
    QualityConfig, RealManifold, auroc, average_ranks, bootstrap_auroc_ci, knn_distance, knn_radii,
    rarity_score, realism_score, spearman, window_features,
)

# 1-D real features 0, 1, 3, 7. Nearest neighbours by hand (k = 1): 0 -> 1 (1), 1 -> 0 (1),
# 3 -> 1 (2), 7 -> 3 (4). Second nearest (k = 2): 0 -> 3 (3), 1 -> 3 (2), 3 -> 0 (3), 7 -> 1 (6).
REAL = torch.tensor([[0.0], [1.0], [3.0], [7.0]])


def test_knn_radii_by_hand():
    torch.testing.assert_close(knn_radii(REAL, k=1), torch.tensor([1.0, 1.0, 2.0, 4.0]))
    torch.testing.assert_close(knn_radii(REAL, k=2, chunk_size=3), torch.tensor([3.0, 2.0, 3.0, 6.0]))


def test_realism_by_hand():
    radii = knn_radii(REAL, k=1)
    # g = 0.5: radius / distance = 1/0.5, 1/0.5, 2/2.5, 4/6.5 -> max 2
    # g = 5.0: 1/5, 1/4, 2/2, 4/2 -> max 2; g = 20: 1/20, 1/19, 2/17, 4/13 -> 4/13
    got = realism_score(torch.tensor([[0.5], [5.0], [20.0]]), REAL, radii, chunk_size=2)
    torch.testing.assert_close(got, torch.tensor([2.0, 2.0, 4.0 / 13.0]))


def test_rarity_by_hand_including_plans_off_the_manifold():
    radii = knn_radii(REAL, k=1)
    # g = 2: inside the spheres of 1 (r 1, d 1) and 3 (r 2, d 1) -> smallest radius 1
    # g = 6: inside the sphere of 7 only (r 4, d 1) -> 4
    # g = 20: in no sphere -> max radius 4 + min(d - r) = 4 + min(19, 18, 15, 9) = 13
    score, on = rarity_score(torch.tensor([[2.0], [6.0], [20.0]]), REAL, radii)
    torch.testing.assert_close(score, torch.tensor([1.0, 4.0, 13.0]))
    assert on.tolist() == [True, True, False]


def test_knn_distance_by_hand():
    # g = 2, k = 2: distances 2, 1, 1, 5 -> mean of the two smallest = 1
    assert knn_distance(torch.tensor([[2.0]]), REAL, k=2).item() == pytest.approx(1.0)


def test_scores_do_not_depend_on_the_chunk_size():
    g = torch.Generator().manual_seed(0)
    real, gen = torch.randn((300, 12), generator=g), torch.randn((50, 12), generator=g)
    a = RealManifold(real, QualityConfig(n_real=300, chunk_size=7)).scores(gen)
    b = RealManifold(real, QualityConfig(n_real=300, chunk_size=1000)).scores(gen)
    for key in a:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-5)


def test_window_features_flatten_all_dims_or_positions():
    w = np.arange(2 * 3 * 4, dtype=np.float32).reshape(2, 3, 4)
    assert window_features(w).shape == (2, 12)
    pos = window_features(w, "positions")
    assert pos.shape == (2, 6) and pos[0].tolist() == [0, 1, 4, 5, 8, 9]


def test_auroc_on_hand_checked_cases():
    # positives 0.35, 0.8 vs negatives 0.1, 0.4: pairs won 0.35>0.1, 0.8>0.1, 0.8>0.4 -> 3/4
    assert auroc([0.1, 0.4, 0.35, 0.8], [0, 0, 1, 1]) == pytest.approx(0.75)
    # positives 0.5, 0.9 vs negatives 0.5, 0.2: a tie counts half -> (0.5 + 1 + 1 + 1) / 4
    assert auroc([0.5, 0.5, 0.2, 0.9], [1, 0, 0, 1]) == pytest.approx(0.875)
    assert auroc([1, 2, 3], [0, 0, 1]) == 1.0 and auroc([3, 2, 1], [0, 0, 1]) == 0.0
    with pytest.raises(ValueError, match="both classes"):
        auroc([1, 2], [1, 1])


def test_average_ranks_share_ties():
    assert average_ranks([10, 20, 20, 5]).tolist() == [2.0, 3.5, 3.5, 1.0]


def test_bootstrap_interval_is_seeded_and_brackets_the_estimate():
    rng = np.random.default_rng(0)
    labels = np.r_[np.zeros(200, bool), np.ones(40, bool)]
    scores = rng.normal(size=240) + 1.0 * labels
    lo, hi = bootstrap_auroc_ci(scores, labels, n_boot=300, seed=1)
    assert lo < auroc(scores, labels) < hi and 0.0 <= lo and hi <= 1.0
    assert (lo, hi) == bootstrap_auroc_ci(scores, labels, n_boot=300, seed=1)
    assert bootstrap_auroc_ci(labels.astype(float), labels, n_boot=50) == (1.0, 1.0)


def test_spearman_sees_only_ranks():
    x = np.array([0.1, 2.0, 0.5, 9.0])
    assert spearman(x, np.exp(x)) == pytest.approx(1.0)
    assert spearman(x, -x) == pytest.approx(-1.0)
