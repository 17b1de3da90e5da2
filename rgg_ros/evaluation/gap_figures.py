"""Figures of the artifact-detection study: score densities (paper Fig. 2, third row), top-K%
curves (the paper's top-K figure) and example plans with low and high restoration gap."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rgg_ros.evaluation.gap_detection import METRIC_LABELS, TOP_K_PERCENTS
from sim_bridge.envs.drawing import draw_maze, draw_trajectory, mark_segments, new_figure, plt, save_figure
from rgg_ros.tasks.maze_geometry import MazeGeometry

DENSITY_BINS = 40
METRIC_COLORS = {"restoration_gap": "tab:red", "realism": "tab:blue", "rarity": "tab:green",
                 "knn_distance": "tab:gray", "path_cells": "tab:olive"}
REFERENCE_METRICS = ("path_cells",)  # drawn dashed: not detectors, only what explains a ranking


def plot_score_densities(metrics: dict[str, np.ndarray], artifact: np.ndarray, path: str | Path,
                         title: str = "") -> Path:
    """One panel per metric: the density of its values for normal and for artifact plans."""
    fig, axes = plt.subplots(1, len(metrics), figsize=(3.6 * len(metrics), 3.0), squeeze=False)
    for ax, (name, values) in zip(axes[0], metrics.items()):
        v = np.asarray(values, dtype=np.float64)
        # realism of a plan sitting on a real sample is huge: clip the bins to the bulk of the data
        lo, hi = np.quantile(v, [0.0, 0.99])
        bins = np.linspace(lo, hi if hi > lo else lo + 1.0, DENSITY_BINS)
        for mask, label, color in ((~artifact, "normal", "tab:blue"), (artifact, "artifact", "tab:red")):
            if mask.any():
                ax.hist(np.clip(v[mask], lo, hi), bins=bins, density=True, alpha=0.5, color=color,
                        label=f"{label} ({int(mask.sum())})")
        ax.set_xlabel(name.replace("_", " ") if name != "realism" else "realism (higher = more real)")
        ax.set_ylabel("density")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    return Path(path)


def plot_top_k(score_curves: dict[str, list[float]], path: str | Path,
               contact_curves: dict[str, list[float]] | None = None, title: str = "") -> Path:
    """Score (and wall-contact rate) of the plans kept within the top-K% of each metric, best first."""
    panels = [(score_curves, "normalized score")]
    if contact_curves:
        panels.append((contact_curves, "wall-contact rate"))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.8 * len(panels), 3.4), squeeze=False)
    for ax, (curves, ylabel) in zip(axes[0], panels):
        for name, values in curves.items():
            ax.plot(TOP_K_PERCENTS, values, "o--" if name in REFERENCE_METRICS else "o-", ms=3,
                    color=METRIC_COLORS.get(name), label=METRIC_LABELS[name])
        ax.set_xlabel("top-K% plans kept by the metric")
        ax.set_ylabel(ylabel)
        ax.set_xticks(TOP_K_PERCENTS)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    save_figure(fig, path)
    return Path(path)


def plot_gap_examples(env: str, world: np.ndarray, crossings: np.ndarray, gaps: np.ndarray,
                      path: str | Path, per_row: int = 4) -> Path:
    """The plans with the lowest (first row) and highest (second row) gaps; crossings in red."""
    order = np.argsort(gaps)
    picks = list(order[:per_row]) + list(order[-per_row:][::-1])
    geometry = MazeGeometry(env)
    fig, axes = new_figure(len(picks), size=3.2)
    for ax, i in zip(axes, picks):
        draw_maze(ax, geometry)
        draw_trajectory(ax, world[i, :, :2], color="tab:blue", lw=1.4)
        mark_segments(ax, world[i, :, :2], crossings[i])
        ax.set_title(f"gap {gaps[i]:.2f}{'  ARTIFACT' if crossings[i].any() else ''}", fontsize=8)
    save_figure(fig, path)
    return Path(path)
