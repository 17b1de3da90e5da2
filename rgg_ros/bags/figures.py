"""Figures of a recorded closed loop: executed trajectories with their plans coloured by
attribution, and the planner's per-plan diagnostics (predicted gap against b, latency)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rgg_ros.bags.reader import BagContents
from rgg_ros.bags.report import PlanRow
from sim_bridge.envs.drawing import draw_maze, draw_trajectory, new_figure, save_figure
from rgg_ros.tasks.maze_geometry import MazeGeometry

PANEL_SIZE = 3.6
MAX_TICKS = 20   # plan ids labelled on the x axis
LEVEL_COLORS = {"OK": "tab:green", "WARN": "tab:orange", "ERROR": "tab:red"}


def draw_episodes(contents: BagContents, env: str, path: str | Path, title: str = "") -> Path:
    """One panel per episode: the executed path (recorded odometry, grey) and its plan's knots,
    each transition coloured by its attribution (one colour when the method has none)."""
    geometry = MazeGeometry(env)
    episodes = contents.episodes
    fig, axes = new_figure(max(len(episodes), 1), size=PANEL_SIZE)
    colorbar = None
    # One colour scale for all panels, so that the colour bar reads the same everywhere.
    values_all = [p.attribution for e in episodes for p in contents.episode_plans(e)
                  if p.attribution is not None and len(p.attribution)]
    vmin = min((float(v.min()) for v in values_all), default=None)
    vmax = max((float(v.max()) for v in values_all), default=None)
    for ax, episode in zip(axes, episodes):
        draw_maze(ax, geometry)
        executed = contents.episode_odom(episode)
        if len(executed) > 1:
            draw_trajectory(ax, executed, color="0.55", lw=1.0, start_goal=False)
        for plan in contents.episode_plans(episode):
            knots = plan.knots_xy
            values = plan.attribution
            if values is not None and len(values) == len(knots) - 1 and np.ptp(values) > 0:
                colorbar = draw_trajectory(ax, knots, values=values, vmin=vmin, vmax=vmax, lw=2.0)
            else:
                draw_trajectory(ax, knots, color="tab:blue", lw=1.6)
        ax.plot(*episode["goal"], "*", color="tab:red", ms=9)
        ax.set_title(f"episode {episode['episode'] + 1} (seed {episode['seed']}): score {episode['normalized_score']:.0f}"
                     f"{'' if episode['success'] else ' (goal not reached)'}", fontsize=8)
    for ax in axes[len(episodes):]:
        ax.axis("off")
    if colorbar is not None:   # beside the last episode (a bar spanning panels defeats tight_layout)
        fig.colorbar(colorbar, ax=axes[len(episodes) - 1], shrink=0.7, label="attribution per transition")
    if title:
        fig.suptitle(title, fontsize=9)
    save_figure(fig, path)
    return Path(path)


def draw_plan_diagnostics(rows: list[PlanRow], path: str | Path, title: str = "") -> Path:
    """Left: predicted restoration gap per plan against the threshold b; right: latency per plan."""
    fig, (ax_gap, ax_lat) = new_figure(2, size=PANEL_SIZE + 0.8)
    x = np.arange(len(rows))
    colors = [LEVEL_COLORS.get(r.level, "0.5") for r in rows]
    gaps = np.array([np.nan if r.predicted_gap is None else r.predicted_gap for r in rows], dtype=float)
    if np.isfinite(gaps).any():
        ax_gap.bar(x, np.nan_to_num(gaps), color=colors)
        thresholds = {r.gap_threshold for r in rows if r.gap_threshold is not None}
        for b in thresholds:
            ax_gap.axhline(b, color="k", ls="--", lw=1, label=f"b = {b:g}")
        ax_gap.legend(fontsize=7)
    else:
        methods = sorted({r.method for r in rows})
        ax_gap.text(0.5, 0.5, f"predicted gap unavailable\n(method {', '.join(methods)})",
                    ha="center", va="center", transform=ax_gap.transAxes, fontsize=9)
        ax_gap.set_yticks([])
    ax_gap.set_title("predicted restoration gap", fontsize=9)
    ax_gap.set_xlabel("plan")
    latency = np.array([np.nan if r.latency_ms is None else r.latency_ms for r in rows], dtype=float)
    ax_lat.bar(x, np.nan_to_num(latency), color=colors)
    ax_lat.set_title("planner latency (ms)", fontsize=9)
    ax_lat.set_xlabel("plan")
    ticks = x if len(x) <= MAX_TICKS else x[:: len(x) // MAX_TICKS + 1]
    for ax in (ax_gap, ax_lat):
        ax.set_xticks(ticks, [rows[i].plan_id for i in ticks])
        ax.set_xlim(-0.6, len(rows) - 0.4)
    if title:
        fig.suptitle(title, fontsize=9)
    save_figure(fig, path)
    return Path(path)
