"""Which of our envs a foreign dataset is for, and the npz layout it must convert into.

A Minari dataset names the gymnasium environment it was collected on (``env_spec.id``); a D4RL file
names it only in its file name (``hopper-medium-v2.hdf5``). Our env names are Maze2D maps
(``maze2d-large``), locomotion ``<robot>-<dataset kind>`` (``hopper-medium``) and the inverted
pendulum ``invertedpendulum-<level>``.
"""
from __future__ import annotations

import re

from rgg_ros.tasks.families import LOCOMOTION, MAZE2D, PENDULUM, family_of
from rgg_ros.tasks.locomotion_spec import DATASET_KINDS, LOCOMOTION_SPECS, robot_of
from rgg_ros.tasks.mujoco_specs import body_of
from rgg_ros.tasks.pendulum_spec import PENDULUM_KINDS, PENDULUM_SPECS

# gymnasium's v5 MuJoCo models are the ones our simulator drives (earlier versions differ in physics)
LOCOMOTION_GYM_IDS = {spec.gym_id: robot for robot, spec in LOCOMOTION_SPECS.items()}
# the sparse-reward PointMaze tasks on D4RL's three layouts (Dense and Diverse variants score or look otherwise)
POINTMAZE_GYM_IDS = {"PointMaze_UMaze-v3": "maze2d-umaze", "PointMaze_Medium-v3": "maze2d-medium",
                     "PointMaze_Large-v3": "maze2d-large"}
# Minari's mujoco/invertedpendulum/<level>-v0 datasets, on gymnasium's v5 model
PENDULUM_GYM_IDS = {spec.gym_id: body for body, spec in PENDULUM_SPECS.items()}
IMPORTABLE_FAMILIES = (MAZE2D, LOCOMOTION, PENDULUM)


def env_of_gym_id(gym_id: str, level: str | None, given: str | None, where: str) -> str:
    """Our env for a dataset collected on ``gym_id``; ``level`` is the dataset's own level name
    (Minari's ``medium`` of ``mujoco/hopper/medium-v0``), ``given`` the env the user named, which
    must agree. A gymnasium id we do not simulate is refused by name."""
    if gym_id in POINTMAZE_GYM_IDS:
        return agree(POINTMAZE_GYM_IDS[gym_id], given, where)
    if gym_id in PENDULUM_GYM_IDS:
        return _leveled(PENDULUM_GYM_IDS[gym_id], gym_id, level, PENDULUM_KINDS, given, where)
    if gym_id in LOCOMOTION_GYM_IDS:
        robot = LOCOMOTION_GYM_IDS[gym_id]
        if level in DATASET_KINDS:
            return agree(f"{robot}-{level}", given, where)
        if given is None:
            raise ValueError(f"{where}: a {gym_id} dataset of level {level!r}, which names none of our "
                             f"{robot} datasets ({', '.join(f'{robot}-{k}' for k in DATASET_KINDS)}); "
                             f"pass --env {robot}-<kind>")
        if _robot_or_none(given) != robot:
            raise ValueError(f"{where}: the dataset is for {gym_id} ({robot}), --env {given} is not")
        return given
    known = ", ".join([*POINTMAZE_GYM_IDS, *LOCOMOTION_GYM_IDS, *PENDULUM_GYM_IDS])
    raise ValueError(f"{where}: collected on {gym_id!r}, which no env of ours simulates; importable: {known}")


def _leveled(body: str, gym_id: str, level: str | None, kinds: tuple[str, ...], given: str | None,
             where: str) -> str:
    """``<body>-<level>`` for a dataset of one of ``kinds``; another level needs --env ``<body>-<kind>``."""
    if level in kinds:
        return agree(f"{body}-{level}", given, where)
    if given is None or body_of(given) != body:
        raise ValueError(f"{where}: a {gym_id} dataset of level {level!r}, which names none of our {body} envs "
                         f"({', '.join(f'{body}-{k}' for k in kinds)}); pass --env {body}-<level>")
    return given


def env_of_d4rl_name(stem: str, given: str | None, where: str) -> str:
    """Our env for a D4RL file named ``<env>-v<N>`` (``hopper-medium-v2``, ``maze2d-large-v1``)."""
    name = re.sub(r"-v\d+$", "", stem)
    try:
        found = name if family_of(name) in IMPORTABLE_FAMILIES else None
    except ValueError:
        found = None
    if found is None:
        if given is None:
            raise ValueError(f"{where}: the file name names none of our envs (D4RL's <env>-v<N>.hdf5, e.g. "
                             f"hopper-medium-v2.hdf5); pass --env")
        return given
    return agree(found, given, where)


def agree(found: str, given: str | None, where: str) -> str:
    if given is not None and given != found:
        raise ValueError(f"{where}: the dataset is for {found}, not --env {given}")
    return found


def _robot_or_none(env: str) -> str | None:
    try:
        return robot_of(env)
    except ValueError:
        return None


def npz_schema(env: str) -> dict[str, tuple[str, tuple[int, ...]]]:
    """The arrays (dtype, trailing shape) our npz readers check for ``env``'s datasets."""
    from sim_bridge.data.dataset_io import SCHEMA
    from sim_bridge.data.locomotion_datasets import locomotion_schema

    family = family_of(env)
    if family == MAZE2D:
        return SCHEMA
    if family in (LOCOMOTION, PENDULUM):
        return locomotion_schema(body_of(env))
    raise ValueError(f"{env}: datasets of the {family} family are read from our own npz only "
                     f"(importable: {', '.join(IMPORTABLE_FAMILIES)})")


def check_sizes(env: str, observation_dim: int, action_dim: int, where: str) -> None:
    """The dataset's observation and action sizes against the domain's (Hopper 11 / 3, ...)."""
    schema = npz_schema(env)
    want = (schema["observations"][1][0], schema["actions"][1][0])
    if (observation_dim, action_dim) != want:
        raise ValueError(f"{where}: observations of size {observation_dim} and actions of size {action_dim}, "
                         f"{env} has {want[0]} and {want[1]}")


def conform(rows: dict, env: str, where: str) -> dict:
    """``rows`` as our npz holds them for ``env``: the schema's arrays only, in its dtypes; a
    missing array or another trailing shape is refused by name."""
    import numpy as np

    out = {}
    for key, (dtype, trailing) in npz_schema(env).items():
        if key not in rows:
            raise ValueError(f"{where}: no {key!r} array, which {env}'s datasets need")
        a = np.asarray(rows[key])
        if a.shape[1:] != trailing:
            raise ValueError(f"{where}: {key!r} has rows of shape {a.shape[1:]}, {env} needs {trailing}")
        out[key] = a.astype(dtype)
    return out
