"""gymnasium's InvertedPendulum-v5, the task as numbers (no simulator): a cart on a rail balancing a
hinged pole, planned in closed loop as the locomotion robots are (a plan per control step, its
first action executed). The simulation is the locomotion simulator's (``sim_bridge.envs.locomotion``
drives any spec of ``rgg_ros.tasks.mujoco_specs``).

Observation (4): the cart's position and the pole's angle (qpos, none left out), then their
velocities; action (1): the force on the cart, in [-3, 3]. An episode ends when the pole leans past
0.2 rad (gymnasium's termination) or after 1,000 steps; the reward is 1 per step upright, so the
return is the number of steps balanced.

Reference returns (the normalized score's 0 and 100), measured here, not taken from a paper:
random, the mean return of uniformly random forces over 100 episodes (seeds 0-99): 5.01; expert,
the time limit (1,000: every step upright), which the noise-free linear controller of
``sim_bridge.data.pendulum_minari`` reaches from every seed we tried. A Minari dataset's own
``ref_min_score`` / ``ref_max_score`` take their place where the dataset carries them.
"""
from __future__ import annotations

from rgg_ros.tasks.locomotion_spec import EPISODE_STEPS, LocomotionSpec

PENDULUM = "invertedpendulum"
# the levels of Minari's official datasets (mujoco/invertedpendulum/<level>-v0); an env is <body>-<level>
PENDULUM_KINDS = ("medium", "expert")
RANDOM_RETURN = 5.01                  # measured: uniformly random forces, seeds 0-99
EXPERT_RETURN = float(EPISODE_STEPS)  # balanced for the whole time limit

PENDULUM_SPECS = {PENDULUM: LocomotionSpec(
    PENDULUM, "InvertedPendulum-v5", observation_dim=4, action_dim=1, random_return=RANDOM_RETURN,
    expert_return=EXPERT_RETURN, terminates=True, control_dt=0.04,   # timestep 0.02 x frame skip 2
    velocity_clip=None, hidden_positions=0, action_limit=3.0)}


def pendulum_of(env: str) -> str:
    """The body of a pendulum env name (``invertedpendulum-medium`` -> ``invertedpendulum``);
    ValueError naming the levels for any other name."""
    body, _, kind = str(env).partition("-")
    if body not in PENDULUM_SPECS or kind not in PENDULUM_KINDS:
        raise ValueError(f"unknown pendulum env {env!r}; expected {PENDULUM}-<level> with level one of "
                         f"{', '.join(PENDULUM_KINDS)}")
    return body
