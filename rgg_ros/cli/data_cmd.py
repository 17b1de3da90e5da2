"""Generate a Maze2D offline dataset with the shortest-path expert (D4RL's recipe).

Writes <out>/<env>.npz (D4RL key names) and <out>/<env>.json (parameters, shapes, content hash).
The same (env, steps, seed) always gives the same data.
"""
from __future__ import annotations

from pathlib import Path

HELP = "generate an offline Maze2D dataset"
DEFAULT_STEPS = 1_000_000
DEFAULT_SEED = 0
DEFAULT_OUT = "data"
DEFAULT_NOISE = 0.1


def add_arguments(p) -> None:
    p.add_argument("env", help="maze2d-umaze | maze2d-medium | maze2d-large")
    p.add_argument("--steps", type=int, default=DEFAULT_STEPS,
                   help=f"simulator steps (default {DEFAULT_STEPS:,}; D4RL: 1M / 2M / 4M)")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED)
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default ./{DEFAULT_OUT})")
    p.add_argument("--noise", type=float, default=DEFAULT_NOISE,
                   help=f"expert action noise std (default {DEFAULT_NOISE})")
    p.add_argument("--no-progress", action="store_true")


def generate(env: str, steps: int, seed: int, out: str | Path, noise: float = DEFAULT_NOISE,
             progress: bool = True) -> tuple[Path, object]:
    """Collect and save one dataset; returns its .npz path and the collection statistics."""
    from sim_bridge.controllers.expert import ExpertConfig
    from sim_bridge.data.collect import collect_maze2d
    from sim_bridge.data.dataset_io import save_dataset

    arrays, stats, params = collect_maze2d(env, steps, seed, ExpertConfig(action_noise=noise), progress=progress)
    params["collection"] = {"steps_per_second": round(stats.steps_per_second, 1),
                            "goals_reached": stats.goals_reached, "goals_stuck": stats.goals_stuck,
                            "reach_rate": stats.reach_rate, "states_in_wall": stats.states_in_wall}
    return Path(save_dataset(out, env, arrays, params)), stats


def run(args) -> int:
    path, stats = generate(args.env, args.steps, args.seed, args.out, args.noise, progress=not args.no_progress)
    print(f"wrote {path} ({stats.steps:,} steps, {stats.steps_per_second:,.0f} steps/s)")
    print(f"expert: {stats.goals_reached} goals reached, {stats.goals_stuck} stuck "
          f"(reach rate {100 * stats.reach_rate:.1f}%), {stats.states_in_wall} states inside walls, "
          f"{stats.wall_contact_steps} steps touching a wall")
    return 0 if stats.states_in_wall == 0 else 1
