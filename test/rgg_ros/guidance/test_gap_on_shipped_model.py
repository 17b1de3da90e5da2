"""On the shipped U-Maze model: real windows restore closer than the same windows made infeasible.

The infeasible version of a real window keeps its first half and mirrors the second half across
U-Maze's middle wall row (y -> -y, vy -> -vy; the maze is symmetric about that row, so both halves
stay in open cells): the only thing wrong with it is one knot-to-knot jump through the wall.
Real windows come from running the expert for a few thousand steps here, not from data/.
"""
import numpy as np
import pytest
import torch

from rgg_ros.bundle import shipped_bundles
from rgg_ros.data.windows import WindowSampler
from rgg_ros.guidance.restoration_gap import GapConfig, restoration_gap

BUNDLE = "maze2d-umaze"
N_WINDOWS = 8
EXPERT_STEPS = 3000
WINDOW_SPACING = 40  # steps between the starts of the windows tried, so they differ


@pytest.fixture(scope="module")
def planner():
    if BUNDLE not in shipped_bundles():
        pytest.skip(f"shipped bundle {BUNDLE} is absent (train it with scripts/train_shipped_bundles.sh)")
    from rgg_ros.planner_factory import load_planner

    return load_planner(BUNDLE)


def mirror_second_half(window: np.ndarray) -> np.ndarray:
    out = window.copy()
    h = len(window) // 2
    out[h:, 1] *= -1.0
    out[h:, 3] *= -1.0
    return out


@pytest.fixture(scope="module")
def real_and_spliced(planner):
    from sim_bridge.data.collect import collect_maze2d

    arrays, _, _ = collect_maze2d(BUNDLE, EXPERT_STEPS, seed=0, progress=False)
    c, geometry = planner.config, planner.domain.geometry
    sampler = WindowSampler(arrays["observations"], arrays["infos/goal"], arrays["timeouts"], c.knots, c.stride)
    real, spliced = [], []
    for which in range(0, len(sampler), WINDOW_SPACING):
        w = sampler.windows(np.array([which]))[0].astype(np.float64)
        s = mirror_second_half(w)
        clean = not geometry.segment_hits_wall(w[:-1, :2], w[1:, :2]).any()
        crossings = geometry.segment_hits_wall(s[:-1, :2], s[1:, :2])
        if clean and crossings.sum() == 1 and crossings[len(w) // 2 - 1]:
            real.append(w)
            spliced.append(s)
        if len(real) == N_WINDOWS:
            break
    assert len(real) == N_WINDOWS, f"only {len(real)} windows where the mirror adds a wall jump"
    return np.stack(real), np.stack(spliced)


def gaps_of(planner, windows: np.ndarray) -> np.ndarray:
    x = torch.from_numpy(planner.normalizer.normalize(windows.astype(np.float32)))
    cond = {0: x[:, 0].clone(), x.shape[1] - 1: x[:, -1].clone()}
    return restoration_gap(planner.diffusion, x, cond, GapConfig(), torch.Generator().manual_seed(0)).numpy()


def test_a_wall_crossing_jump_raises_the_restoration_gap(planner, real_and_spliced):
    real, spliced = real_and_spliced
    g_real, g_spliced = gaps_of(planner, real), gaps_of(planner, spliced)
    assert g_spliced.mean() > g_real.mean()
    assert np.all(g_spliced > g_real), (g_real, g_spliced)
