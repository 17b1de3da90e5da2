"""Do the gap predictor's attribution maps point at the transitions that cross a wall?

RGG+ regularizes guidance with the attribution map M of G; the paper shows maps that light up at
the infeasible part of a plan. Here that is measured on labelled plans: for the plans that cross
a wall, (1) the AUROC of the per-transition attribution for telling crossing transitions from the
other transitions of the same plans, (2) the pointing game: how often the transition of highest
attribution lies within ``tolerance`` transitions of a crossing, beside the rate a uniformly
random pick would reach. A figure draws artifact plans coloured by attribution, crossings marked.

The maps of our predictors peak at the first and last transition, whose outer knots are the
inpainted start and goal (no sampler step can change them), so both metrics are also reported
over the free transitions only (``free_transitions``), and the figure's colours use those.
"""
from __future__ import annotations

import numpy as np
import torch

from rgg_ros.guidance.attribution import attribution_map, per_transition
from rgg_ros.guidance.sample_quality import auroc

BATCH = 250  # plans per attribution pass (bounds memory of the backward pass at 96 knots)


def transition_attributions(predictor, x: torch.Tensor, method: str) -> tuple[np.ndarray, np.ndarray]:
    """Per-transition attribution (N, K-1) and predicted gap (N,) of normalized plans at t = 0."""
    maps, gaps = [], []
    for s in range(0, len(x), BATCH):
        xb = x[s:s + BATCH].detach().requires_grad_(True)
        m, g = attribution_map(predictor, xb, torch.zeros(len(xb), dtype=torch.long), method)
        maps.append(per_transition(m.detach()).numpy())
        gaps.append(g.detach().numpy())
    return np.concatenate(maps).astype(np.float64), np.concatenate(gaps).astype(np.float64)


def near_crossing(crossings: np.ndarray, tolerance: int) -> np.ndarray:
    """(N, K-1) True where a transition lies within ``tolerance`` transitions of a crossing."""
    near = crossings.copy()
    for shift in range(1, tolerance + 1):
        near[:, shift:] |= crossings[:, :-shift]
        near[:, :-shift] |= crossings[:, shift:]
    return near


def free_transitions(a: np.ndarray) -> np.ndarray:
    """(N, K-1) -> (N, K-3): the transitions that touch neither the start nor the goal knot."""
    return a[:, 1:-1]


def localization(maps: np.ndarray, crossings: np.ndarray, tolerance: int = 1) -> dict:
    """Transition-level AUROC and pointing-game hit rate over the plans that cross a wall.

    Maps are min-max scaled within each plan first, so the pooled AUROC asks where in a plan the
    map is high, not which plans have large maps.
    """
    artifact = crossings.any(axis=1)
    if not artifact.any():
        return {"artifact_plans": 0, "transition_auroc": None, "pointing_hit_rate": None,
                "pointing_chance": None, "tolerance": tolerance}
    m, c = maps[artifact], crossings[artifact]
    lo, hi = m.min(axis=1, keepdims=True), m.max(axis=1, keepdims=True)
    scaled = (m - lo) / np.where(hi > lo, hi - lo, 1.0)
    near = near_crossing(c, tolerance)
    hits = near[np.arange(len(m)), m.argmax(axis=1)]
    return {"artifact_plans": int(artifact.sum()),
            "transition_auroc": auroc(scaled.ravel(), c.ravel()),
            "pointing_hit_rate": float(hits.mean()),
            "pointing_chance": float(near.mean(axis=1).mean()),
            "tolerance": tolerance}


def plot_attribution_maps(env: str, world: np.ndarray, maps: np.ndarray, crossings: np.ndarray,
                          gaps: np.ndarray, path, title: str = "") -> None:
    """One panel per plan: the plan coloured by attribution (yellow = high), crossings in red."""
    from sim_bridge.envs.drawing import draw_maze, draw_trajectory, mark_segments, new_figure, save_figure
    from rgg_ros.tasks.maze_geometry import MazeGeometry

    geometry = MazeGeometry(env)
    fig, axes = new_figure(len(world), size=3.6)
    for ax, w, m, c, g in zip(axes, world, maps, crossings, gaps):
        draw_maze(ax, geometry)
        mark_segments(ax, w[:, :2], c, color="#ff000070", lw=7.0)  # translucent: colours show through
        inner = free_transitions(m[None])[0]
        draw_trajectory(ax, w[:, :2], values=m, cmap="viridis", lw=2.2, vmin=inner.min(), vmax=inner.max())
        ax.set_title(f"predicted gap {g:.3f}, {int(c.sum())} crossing(s)", fontsize=8)
    for ax in axes[len(world):]:
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
