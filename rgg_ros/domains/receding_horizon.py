"""Receding-horizon execution: plan from the current state at every control step, execute the
first planned action, repeat until the body falls or the time limit ends the episode.

All episodes of an evaluation advance in lockstep, so each control step plans for every running
episode in one batch (a CPU samples a batch of plans far faster than the same plans one by one).
Step t's plans are drawn with seed ``step_seed(seed, t)``; the episodes still running at t share
that batch, so a run is reproducible as a whole.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from rgg_ros.domains.base import EpisodeTask, PlanningInputError

SEED_STRIDE = 1_000_003   # keeps the per-step seeds of different --seed values apart


def step_seed(seed: int, t: int) -> int:
    return seed * SEED_STRIDE + t


@dataclass
class EpisodeLog:
    """What one closed-loop episode did, step by step."""

    episode_return: float = 0.0
    steps: int = 0
    fell: bool = False                   # terminated before the time limit
    refused: str | None = None           # a state the planner refused (the episode ends there)
    dynamic_errors: list = field(default_factory=list)    # first planned transition vs the simulator
    infeasible_plans: int = 0            # plans the domain's check rejected
    checked_plans: int = 0               # plans the check could be made for
    clipped_plans: int = 0               # plans with an action outside the bounds (clipped)
    values: list = field(default_factory=list)            # J of each executed plan, where known
    plan_ms: list = field(default_factory=list)           # the batch's time per control step


def run_receding_horizon(planner, sims, tasks: list[EpisodeTask], seed: int, max_steps: int,
                         first_step_error: Callable[[np.ndarray, np.ndarray], float],
                         progress: Callable[[int], None] | None = None) -> list[EpisodeLog]:
    """Run every task's episode in its simulator (``sims[i]`` for ``tasks[i]``); each simulator's
    ``reset(seed)`` returns the first observation and ``step(action)`` an object with
    ``observation, reward, terminated, truncated``. ``first_step_error(reached, planned)`` scores a
    plan's first transition against what the simulator did."""
    logs = [EpisodeLog() for _ in tasks]
    obs = [sim.reset(task.seed) for sim, task in zip(sims, tasks)]
    active = list(range(len(tasks)))
    for t in range(max_steps):
        if not active:
            break
        try:
            plans = planner.plan_batch(np.stack([obs[i] for i in active]), seed=step_seed(seed, t))
        except PlanningInputError:
            plans = plan_one_by_one(planner, obs, active, step_seed(seed, t), logs)
        finished = []
        for i, plan in zip(active, plans):
            log = logs[i]
            if plan is None:                 # refused: the episode ends at this state
                finished.append(i)
                continue
            step = sims[i].step(plan.actions[0])
            log.episode_return += step.reward
            log.steps += 1
            log.clipped_plans += int(plan.clipped_actions > 0)
            log.dynamic_errors.append(float(first_step_error(step.observation, plan.states[1])))
            if plan.infeasible is not None:
                log.checked_plans += 1
                log.infeasible_plans += int(plan.infeasible.any())
            if plan.value is not None:
                log.values.append(plan.value)
            log.plan_ms.append(plan.timings.get("total_ms", 0.0))
            obs[i] = step.observation
            if step.terminated or step.truncated:
                log.fell = bool(step.terminated)
                finished.append(i)
        for i in finished:
            active.remove(i)
        if progress is not None and finished:
            progress(len(finished))
    if progress is not None and active:
        progress(len(active))
    return logs


def plan_one_by_one(planner, obs, active, seed, logs, goals=None) -> list:
    """The batch held a state the planner refuses: plan the others alone, None for the refused
    (its log's ``refused`` says why); ``goals[i]`` goes with ``obs[i]`` where the domain takes one."""
    plans = []
    for j, i in enumerate(active):
        try:
            plans.append(planner.plan(obs[i], None if goals is None else goals[i], seed=seed + j))
        except PlanningInputError as e:
            logs[i].refused = str(e)
            plans.append(None)
    return plans
