"""A D4RL-layout hdf5 file (``observations``, ``actions``, ``rewards``, ``terminals``, ``timeouts``,
optional ``next_observations`` and ``infos/...``), read with h5py into our rows.

The env comes from D4RL's file name (``hopper-medium-v2.hdf5``, ``maze2d-large-v1.hdf5``) or --env.
Episodes end at every terminal or time-out; a last row that ends none (a file cut mid-episode) is
taken as a time-out. Locomotion files need ``next_observations`` (D4RL's v2 files have it: the
state after a fall is in no other row). Maze2D files are in D4RL's frame and hold their goals as
``infos/goal``: both are moved to ours (``rgg_ros.datasets.maze_frames``). D4RL files carry no
reference returns: scores use D4RL's tables.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rgg_ros.datasets.env_names import check_sizes, conform, env_of_d4rl_name
from rgg_ros.datasets.imported import DatasetHeader
from rgg_ros.datasets.source import D4RL, DatasetSource
from rgg_ros.tasks.families import MAZE2D, family_of

REQUIRED = ("observations", "actions", "rewards", "terminals", "timeouts")


def read_header(path: str | Path, env: str | None = None) -> DatasetHeader:
    """The header of the file at ``path`` (its env from the file name, or ``env``)."""
    p = Path(path)
    where = f"d4rl:{path}"
    if not p.is_file():
        raise FileNotFoundError(f"{where}: hdf5 file not found")
    ours = env_of_d4rl_name(p.stem, env, where)
    stat = p.resolve().stat()
    return DatasetHeader(DatasetSource(D4RL, str(path)), ours,
                         {"path": str(p.resolve()), "size": stat.st_size, "mtime_ns": stat.st_mtime_ns}, None,
                         {"d4rl_file": p.name})


def read_rows(header: DatasetHeader) -> dict[str, np.ndarray]:
    """The file's arrays as our npz rows for ``header.env``."""
    import h5py

    where = str(header.source)
    try:
        with h5py.File(header.source.location, "r") as f:
            missing = [k for k in REQUIRED if k not in f]
            if missing:
                raise ValueError(f"{where}: missing arrays {missing} (a D4RL file has {', '.join(REQUIRED)})")
            wanted = [*REQUIRED, "next_observations", "infos/goal"]
            arrays = {k: np.asarray(f[k]) for k in wanted if k in f}
    except OSError as e:
        raise ValueError(f"{where}: truncated or not an hdf5 file ({e})") from None
    n = len(arrays["observations"])
    if n == 0:
        raise ValueError(f"{where}: the file holds no rows")
    for key, a in arrays.items():
        if a.ndim == 0 or len(a) != n:
            raise ValueError(f"{where}: {key!r} has {len(a) if a.ndim else 0} rows, observations {n} (truncated?)")
    obs, act = arrays["observations"], arrays["actions"]
    check_sizes(header.env, obs.shape[1] if obs.ndim == 2 else -1, act.shape[1] if act.ndim == 2 else -1, where)
    terminals = arrays["terminals"].astype(bool).reshape(n)
    timeouts = arrays["timeouts"].astype(bool).reshape(n) & ~terminals
    timeouts[-1] |= not terminals[-1]
    rows = {**arrays, "rewards": arrays["rewards"].reshape(n), "terminals": terminals, "timeouts": timeouts}
    if family_of(header.env) == MAZE2D:
        rows.update(_maze_rows(rows, header.env, where))
    elif "next_observations" not in rows:
        raise ValueError(f"{where}: no 'next_observations' array, which {header.env}'s datasets need "
                         f"(D4RL's v2 locomotion files have it)")
    return conform(rows, header.env, where)


def _maze_rows(rows: dict, env: str, where: str) -> dict:
    from rgg_ros.datasets.maze_frames import check_states_in_maze, d4rl_positions_to_world, d4rl_vectors_to_world

    if "infos/goal" not in rows:
        raise ValueError(f"{where}: no 'infos/goal' array, which {env}'s datasets need (D4RL's maze2d files have it)")
    obs = rows["observations"]
    xy = d4rl_positions_to_world(obs[:, :2], env)
    check_states_in_maze(xy, env, where)
    return {"observations": np.concatenate([xy, d4rl_vectors_to_world(obs[:, 2:4])], axis=1),
            "actions": d4rl_vectors_to_world(rows["actions"]),
            "infos/goal": d4rl_positions_to_world(rows["infos/goal"], env)}
