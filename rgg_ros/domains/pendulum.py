"""gymnasium's InvertedPendulum-v5 as a planning domain: the locomotion domain's closed loop,
dynamics check and data handling, bound to the cart and pole.

Plans hold actions and observations ((K, 1 + 4): the force on the cart, then cart position, pole
angle and their velocities). There is no goal and no value function: the start state is inpainted
at knot 0 and the plan imitates the dataset's behaviour from there (plain Diffuser; the dataset's
controller is what "good" means). A transition is infeasible when the simulator, put in the planned
state and pushed by the planned force, lands farther from the planned next state than the threshold
measured on the dataset (``rgg_ros.domains.dynamics_check``, as for locomotion). Episodes are closed
loop, up to 1,000 steps; the pole leaning past 0.2 rad ends one (a fall). The score is the return
normalized with ``rgg_ros.tasks.pendulum_spec``'s references, or the dataset's own.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.domains.base import INVALID_INPUT, PlanningInputError, StateLayout
from rgg_ros.domains.dynamics_check import DynamicsScale
from rgg_ros.domains.locomotion import CPU_DDIM_STEPS, DIFFUSION_STEPS, REFERENCE_BATCH, LocomotionDomain
from rgg_ros.tasks.families import PENDULUM as FAMILY
from rgg_ros.tasks.pendulum_spec import pendulum_of

LAYOUT = StateLayout(observations=("slider", "hinge", "slider_vel", "hinge_vel"), actions=("slider_force",))
# MuJoCo's joint ranges of the v5 model: the rail (m) and the hinge (rad; the pole lies flat at
# +-pi/2). The limits are soft: a cart pushed against the rail's end sits a few mm past it (1.013
# measured), so a start is refused only beyond JOINT_LIMIT_MARGIN, where no cart gets.
JOINT_RANGES = {"slider": (-1.0, 1.0), "hinge": (-np.pi / 2, np.pi / 2)}
JOINT_LIMIT_MARGIN = 0.1
# A small model: the task is four numbers and a stabilizing push, and a plan of 8 steps (0.32 s)
# sees the pole's next swing
MODEL = {"horizon": 8, "dim_mults": (1, 2)}
CANDIDATES = 1     # no value function to rank candidates by: one plan per step


class PendulumDomain(LocomotionDomain):
    family = FAMILY
    value_guided = False

    def __init__(self, env: str, dynamics: DynamicsScale | None = None):
        """``dynamics``: the check's scale; measured on the default dataset when first needed."""
        self._bind(env, pendulum_of(env), LAYOUT, dynamics)

    def _check_body(self, s: np.ndarray) -> None:
        for k, (joint, (lo, hi)) in enumerate(JOINT_RANGES.items()):
            if not lo - JOINT_LIMIT_MARGIN <= s[k] <= hi + JOINT_LIMIT_MARGIN:
                raise PlanningInputError(f"start {joint} = {s[k]:.3f} is outside its range [{lo:.3f}, {hi:.3f}] "
                                         f"(by more than the soft limits' {JOINT_LIMIT_MARGIN:g})", INVALID_INPUT)

    def planner_defaults(self, method: str | None = None, latency_bound: bool | None = None):
        """Plain Diffuser, DDIM over the CPU's steps, one candidate (nothing to rank by)."""
        from rgg_ros.planner_config import PlannerConfig, SamplerConfig, SelectionConfig

        return PlannerConfig(method=method or "diffuser", sampler=SamplerConfig("ddim", CPU_DDIM_STEPS),
                             selection=SelectionConfig(n_samples=CANDIDATES))

    def training_defaults(self) -> dict:
        return {**MODEL, "stride": 1, "n_timesteps": DIFFUSION_STEPS, "plan_actions": True,
                "clip_denoised": False, "batch_size": REFERENCE_BATCH}

    def table_references(self) -> tuple[float, float, str]:
        return (self.spec.random_return, self.spec.expert_return,
                f"reference returns of {self.spec.gym_id} measured in rgg_ros/tasks/pendulum_spec.py")
