"""Which task family an env name belongs to: the one answer both the planner's side (domains,
messages, demos, fuzzing) and the simulator's side (its bridges) look their parts up by.

A family's env names: Maze2D maps (``maze2d-large``), locomotion ``<robot>-<dataset>``
(``hopper-medium``), block stacking (``kuka-stacking``, ``kuka-stacking-conditional``), the inverted
pendulum ``invertedpendulum-<level>`` (``invertedpendulum-medium``).
"""
from __future__ import annotations

from rgg_ros.tasks.locomotion_spec import DATASET_KINDS, LOCOMOTION_SPECS, robot_of
from rgg_ros.tasks.maze_maps import MAZE_SPECS
from rgg_ros.tasks.pendulum_spec import PENDULUM_KINDS, PENDULUM_SPECS, pendulum_of
from rgg_ros.tasks.stacking_spec import ENVS as STACKING_ENVS

MAZE2D = "maze2d"
LOCOMOTION = "locomotion"
STACKING = "stacking"
PENDULUM = "pendulum"


def _parses(parse, env: str) -> bool:
    try:
        parse(env)
    except ValueError:
        return False
    return True


# family -> whether it plans an env name; a new family adds its row (and its row of rgg_ros.families)
ACCEPTS = {MAZE2D: lambda env: env in MAZE_SPECS, LOCOMOTION: lambda env: _parses(robot_of, env),
           STACKING: lambda env: env in STACKING_ENVS, PENDULUM: lambda env: _parses(pendulum_of, env)}
FAMILY_NAMES = tuple(ACCEPTS)


def family_of(env: str) -> str:
    """The family of ``env``; ValueError naming every env form for a name no family accepts."""
    for family, accepts in ACCEPTS.items():
        if accepts(env):
            return family
    # the family a name was meant for says what it expects: a maze, a robot's datasets
    head = str(env).partition("-")[0]
    meant = ("maze", ", ".join(MAZE_SPECS)) if head == "maze2d" else \
        ("locomotion dataset", f"{head}-{'|'.join(DATASET_KINDS)}") if head in LOCOMOTION_SPECS else \
        ("pendulum dataset", f"{head}-{'|'.join(PENDULUM_KINDS)}") if head in PENDULUM_SPECS else None
    if meant:
        raise ValueError(f"unknown {meant[0]} {env!r}; known: {meant[1]}")
    others = [f for f in ACCEPTS if f not in (MAZE2D, LOCOMOTION, STACKING, PENDULUM)]
    raise ValueError(f"unknown env {env!r}: expected a Maze2D map ({', '.join(MAZE_SPECS)}), a locomotion "
                     f"<robot>-<dataset> (e.g. hopper-medium), block stacking ({', '.join(STACKING_ENVS)}) "
                     f"or the inverted pendulum (invertedpendulum-<level>, e.g. invertedpendulum-medium)"
                     + (f", or an env of {', '.join(others)}" if others else ""))


def known_env(env) -> bool:
    """Whether any family plans ``env``."""
    try:
        family_of(str(env))
    except ValueError:
        return False
    return True
