"""Figures of evaluated plans: plans over the maze, wall-crossing transitions marked."""
from __future__ import annotations

from pathlib import Path

from sim_bridge.envs.drawing import draw_maze, draw_trajectory, mark_segments, new_figure, save_figure
from rgg_ros.tasks.maze_geometry import MazeGeometry


def plot_plans(env: str, drawn: list[dict], path: str | Path, title: str = "") -> Path:
    """One panel per plan: what the ball did (grey), the plan (blue, or coloured by its
    per-transition attribution when the planner has a gap predictor: red = high), wall crossings
    (thick red)."""
    geometry = MazeGeometry(env)
    fig, axes = new_figure(len(drawn), size=3.6)
    for ax, d in zip(axes, drawn):
        draw_maze(ax, geometry)
        draw_trajectory(ax, d["executed"], color="0.55", lw=1.0, start_goal=False)
        attribution = d.get("attribution")
        mark_segments(ax, d["plan"], d["crossings"], color="red", lw=4.0)
        if attribution is None:
            draw_trajectory(ax, d["plan"], color="tab:blue", lw=1.6)
        else:
            draw_trajectory(ax, d["plan"], values=attribution, cmap="viridis", lw=2.0)
        ax.set_title(d.get("label", ""), fontsize=8)
    for ax in axes[len(drawn):]:
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    save_figure(fig, path)
    return Path(path)
