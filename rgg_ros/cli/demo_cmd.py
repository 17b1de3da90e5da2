"""The headless demo. For now: collect a small Maze2D-Large dataset and draw it over the maze.

(The closed-loop planner demo replaces this once the planner node exists.)
"""
from __future__ import annotations

from pathlib import Path

HELP = "run the headless demo"


def add_arguments(p) -> None:
    p.add_argument("--env", default="maze2d-large")
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--out", default="out/demo")


def run(args) -> int:
    import numpy as np

    from sim_bridge.data.collect import collect_maze2d
    from sim_bridge.data.dataset_io import load_dataset, save_dataset
    from sim_bridge.envs.drawing import draw_maze, draw_trajectory, new_figure, save_figure
    from sim_bridge.envs.geometry import MazeGeometry

    out = Path(args.out)
    arrays, stats, params = collect_maze2d(args.env, args.steps, seed=0)
    path = save_dataset(out, args.env, arrays, params)
    arrays, _ = load_dataset(path)  # read back through the verifying loader
    geometry = MazeGeometry(args.env)
    fig, (ax,) = new_figure(1, size=6)
    draw_maze(ax, geometry)
    xy = arrays["observations"][:, :2]
    cuts = np.flatnonzero(arrays["timeouts"]) + 1
    for seg in np.split(xy, cuts):
        if len(seg) > 1:
            draw_trajectory(ax, seg, color="tab:blue", lw=0.6, alpha=0.5, start_goal=False)
    ax.set_title(f"{args.env}: {stats.steps:,} expert steps, {stats.goals_reached} goals reached")
    png = out / f"{args.env}-dataset.png"
    save_figure(fig, png)
    print(f"dataset {path}: {stats.steps:,} steps at {stats.steps_per_second:,.0f} steps/s, "
          f"{stats.states_in_wall} states in walls")
    print(f"picture {png}")
    return 0
