"""Every gymnasium MuJoCo task planned in closed loop, by its body's name: the locomotion robots
and the inverted pendulum. What steps a body (its simulator, the one-step dynamics check, its
dataset layout) looks its numbers up here, whichever family plans it."""
from __future__ import annotations

from rgg_ros.tasks.locomotion_spec import LOCOMOTION_SPECS, LocomotionSpec, robot_of
from rgg_ros.tasks.pendulum_spec import PENDULUM_SPECS, pendulum_of

MUJOCO_SPECS: dict[str, LocomotionSpec] = {**LOCOMOTION_SPECS, **PENDULUM_SPECS}


def mujoco_spec(name: str) -> LocomotionSpec:
    """The spec of body ``name`` (hopper, invertedpendulum, ...); an unknown one is refused by name."""
    if name not in MUJOCO_SPECS:
        raise ValueError(f"unknown MuJoCo body {name!r}; expected one of {', '.join(MUJOCO_SPECS)}")
    return MUJOCO_SPECS[name]


def body_of(env: str) -> str | None:
    """The body an env name plans (hopper-medium -> hopper, invertedpendulum-medium ->
    invertedpendulum); None for an env of another family."""
    for parse in (robot_of, pendulum_of):
        try:
            return parse(env)
        except ValueError:
            continue
    return None
