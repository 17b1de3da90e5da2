"""A Minari dataset, read offline from ``$MINARI_DATASETS_PATH`` (``minari.load_dataset`` without
download), into our rows.

The env comes from the dataset's ``env_spec`` (``Hopper-v5``, ``PointMaze_Large-v3``) and, for
locomotion, its level (``medium`` of ``mujoco/hopper/medium-v0``). PointMaze's dict observations
become (x, y, vx, vy) with the desired goal as ``infos/goal``; its env spec's maze map must be the
layout of our maze. Minari's ``ref_min_score`` / ``ref_max_score``, where the dataset has them, are
its reference returns.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from rgg_ros.datasets.env_names import check_sizes, conform, env_of_gym_id
from rgg_ros.datasets.episodes import Episode, episodes_to_rows
from rgg_ros.datasets.imported import DatasetHeader, ReferenceReturns
from rgg_ros.datasets.source import MINARI, DatasetSource
from rgg_ros.tasks.families import MAZE2D, family_of

MAZE_KEYS = ("observation", "desired_goal")   # PointMaze's dict observation: (x, y, vx, vy) and the goal


def open_dataset(dataset_id: str):
    """``minari.load_dataset(dataset_id)`` without download; a missing dataset is one line naming
    the command that downloads it."""
    import minari
    from minari.storage.datasets_root_dir import get_dataset_path

    where = f"minari:{dataset_id}"
    try:
        minari.dataset.minari_dataset.parse_dataset_id(dataset_id)
    except (ValueError, AssertionError) as e:
        raise ValueError(f"{where}: not a Minari dataset id ({e})") from None
    data = Path(get_dataset_path(dataset_id)) / "data"
    if not data.is_dir():
        root = os.environ.get("MINARI_DATASETS_PATH") or "~/.minari/datasets"
        raise FileNotFoundError(f"{where}: not found under {root}; where there is a network run "
                                f"`minari download {dataset_id}` (then copy it under $MINARI_DATASETS_PATH here)")
    try:
        return minari.load_dataset(dataset_id)
    except Exception as e:   # noqa: BLE001 (h5py, json and Minari's own asserts: a damaged dataset)
        raise ValueError(f"{where}: unreadable Minari dataset ({type(e).__name__}: {e})") from None


def read_header(dataset_id: str, env: str | None = None) -> tuple[DatasetHeader, object]:
    """The header of ``dataset_id`` (our env, fingerprint, reference returns) and the open dataset."""
    import minari

    where = f"minari:{dataset_id}"
    dataset = open_dataset(dataset_id)
    spec = dataset.env_spec
    if spec is None:
        raise ValueError(f"{where}: the dataset names no env_spec, so no env of ours can be told from it")
    _, _, level_version = dataset_id.rpartition("/")
    _, level, _ = minari.dataset.minari_dataset.parse_dataset_id(level_version)
    ours = env_of_gym_id(spec.id, level, env, where)
    if family_of(ours) == MAZE2D and "maze_map" in (spec.kwargs or {}):
        from rgg_ros.datasets.maze_frames import check_maze_map

        check_maze_map(spec.kwargs["maze_map"], ours, where)
    observation_dim, action_dim = _space_sizes(dataset, ours, where)
    check_sizes(ours, observation_dim, action_dim, where)
    meta = dataset.storage.metadata
    ref = None
    if meta.get("ref_min_score") is not None and meta.get("ref_max_score") is not None:
        ref = ReferenceReturns(float(meta["ref_min_score"]), float(meta["ref_max_score"]),
                               f"{where} (ref_min_score, ref_max_score)")
    files = sorted(p for p in Path(dataset.storage.data_path).rglob("*") if p.is_file())
    fingerprint = {"dataset_id": dataset_id, "total_episodes": int(dataset.total_episodes),
                   "total_steps": int(dataset.total_steps),
                   "files": {p.name: [p.stat().st_size, p.stat().st_mtime_ns] for p in files}}
    header = DatasetHeader(DatasetSource(MINARI, dataset_id), ours, fingerprint, ref,
                           {"gym_id": spec.id, "minari_version": str(meta.get("minari_version"))})
    return header, dataset


def read_rows(header: DatasetHeader, dataset) -> dict[str, np.ndarray]:
    """Every episode of the open ``dataset`` as our npz rows for ``header.env``."""
    where = str(header.source)
    maze = family_of(header.env) == MAZE2D
    try:
        episodes = [_episode(ep, maze, where) for ep in dataset.iterate_episodes()]
    except (KeyError, OSError, ValueError, TypeError) as e:
        raise ValueError(f"{where}: truncated or malformed episode data ({type(e).__name__}: {e})") from None
    rows = conform(episodes_to_rows(episodes, where, with_goals=maze), header.env, where)
    if maze:
        from rgg_ros.datasets.maze_frames import check_states_in_maze

        check_states_in_maze(rows["observations"][:, :2], header.env, where)
    return rows


def _episode(ep, maze: bool, where: str) -> Episode:
    obs = ep.observations
    goals = None
    if maze:
        if not isinstance(obs, dict) or not set(MAZE_KEYS) <= set(obs):
            raise ValueError(f"{where}: PointMaze observations must be dicts with {', '.join(MAZE_KEYS)}")
        obs, goals = np.asarray(obs["observation"]), np.asarray(obs["desired_goal"])
    return Episode(np.asarray(obs), np.asarray(ep.actions), np.asarray(ep.rewards), np.asarray(ep.terminations),
                   np.asarray(ep.truncations), goals)


def _space_sizes(dataset, env: str, where: str) -> tuple[int, int]:
    """(observation size, action size) of the dataset's spaces: Box spaces, PointMaze's a Dict."""
    import gymnasium as gym

    obs_space, act_space = dataset.observation_space, dataset.action_space
    if family_of(env) == MAZE2D:
        if not isinstance(obs_space, gym.spaces.Dict) or not set(MAZE_KEYS) <= set(obs_space.spaces):
            raise ValueError(f"{where}: {env} needs PointMaze's dict observations ({', '.join(MAZE_KEYS)}), "
                             f"the dataset has {obs_space}")
        goal = obs_space.spaces["desired_goal"]
        if goal.shape != (2,):
            raise ValueError(f"{where}: desired_goal of shape {goal.shape}, {env}'s goals are (x, y)")
        obs_space = obs_space.spaces["observation"]
    for name, space in (("observation", obs_space), ("action", act_space)):
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"{where}: the {name} space must be a flat Box, the dataset has {space}")
    return int(obs_space.shape[0]), int(act_space.shape[0])
