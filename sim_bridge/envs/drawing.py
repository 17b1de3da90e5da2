"""Matplotlib helpers that draw a maze and trajectories over it (every figure uses these)."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # headless: figures are written to files, never shown
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from rgg_ros.tasks.maze_geometry import MazeGeometry  # noqa: E402


def draw_maze(ax, geometry: MazeGeometry, wall_color: str = "#3b3b3b") -> None:
    """Walls as filled squares, world coordinates, equal aspect, no ticks."""
    s = geometry.cell_size
    for r, c in geometry.wall_cells:
        x, y = geometry.cell_to_world((r, c))
        ax.add_patch(Rectangle((x - s / 2, y - s / 2), s, s, color=wall_color, lw=0))
    xmin, xmax, ymin, ymax = geometry.bounds
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def draw_trajectory(ax, xy, values=None, color="tab:blue", cmap="coolwarm", vmin=None, vmax=None,
                    lw: float = 1.5, alpha: float = 1.0, label: str | None = None,
                    start_goal: bool = True):
    """A path through (H, 2) world points; with ``values`` (H-1,) each segment is coloured by it.

    Returns the LineCollection (for a colour bar) or the Line2D.
    """
    xy = np.asarray(xy, dtype=float)
    if values is None:
        (artist,) = ax.plot(xy[:, 0], xy[:, 1], color=color, lw=lw, alpha=alpha, label=label)
    else:
        segments = np.stack([xy[:-1], xy[1:]], axis=1)
        artist = LineCollection(segments, cmap=cmap, lw=lw, alpha=alpha, label=label)
        artist.set_array(np.asarray(values, dtype=float))
        if vmin is not None or vmax is not None:
            artist.set_clim(vmin, vmax)
        ax.add_collection(artist)
    if start_goal:
        ax.plot(*xy[0], "o", color="tab:green", ms=5)
        ax.plot(*xy[-1], "*", color="tab:red", ms=9)
    return artist


def mark_segments(ax, xy, mask, color="red", lw: float = 3.0) -> None:
    """Overdraw the segments xy[i] -> xy[i+1] where mask[i] is True (e.g. wall crossings)."""
    xy = np.asarray(xy, dtype=float)
    for i in np.flatnonzero(mask):
        ax.plot(xy[i:i + 2, 0], xy[i:i + 2, 1], color=color, lw=lw, solid_capstyle="round")


def new_figure(n: int = 1, size: float = 4.0):
    cols = min(n, 4)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(size * cols, size * rows * 0.8), squeeze=False)
    return fig, axes.ravel()


def save_figure(fig, path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
