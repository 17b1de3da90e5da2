"""A fixed number of consecutive plans per episode (block stacking): plan from the current state,
execute the whole plan, plan again from where it left the world.

Episodes advance in lockstep: every running episode's k-th plan is drawn in one batch with seed
``plan_seed(seed, k)``, so a run is reproducible as a whole.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from rgg_ros.domains.base import EpisodeTask, PlanningInputError
from rgg_ros.domains.receding_horizon import plan_one_by_one

SEED_STRIDE = 1_000_003


def plan_seed(seed: int, k: int) -> int:
    return seed * SEED_STRIDE + k


@dataclass
class SequenceLog:
    """What one episode of consecutive plans did."""

    reward: int = 0                       # unconditional reward at the end
    order_reward: int = 0                 # conditional reward (pairs of the goal order) at the end
    steps: int = 0
    refused: str | None = None
    kinds: dict = field(default_factory=dict)      # artifact kind -> any plan of the episode showed it
    plan_ms: list = field(default_factory=list)
    plans: list = field(default_factory=list)      # the executed plans' states (K, O)


def run_plan_sequence(planner, sims, tasks: list[EpisodeTask], seed: int, plans_per_episode: int,
                      plan_steps: int, artifact_kinds: Callable[[np.ndarray], dict],
                      max_steps: int | None = None, progress: Callable[[int], None] | None = None,
                      keep_plans: bool = False) -> list[SequenceLog]:
    """Run every task's episode in ``sims[i]`` (``reset_episode(seed)``, ``execute(action)``,
    ``reward(goal_order)``); ``artifact_kinds(states)`` flags each plan's transitions by kind."""
    logs = [SequenceLog() for _ in tasks]
    state = [sim.reset_episode(task.seed) for sim, task in zip(sims, tasks)]
    active = list(range(len(tasks)))
    limit = plans_per_episode * plan_steps if max_steps is None else max_steps
    for k in range(plans_per_episode):
        if not active or k * plan_steps >= limit:
            break
        goals = None if tasks[0].goal is None else np.stack([tasks[i].goal for i in active])
        try:
            plans = planner.plan_batch(np.stack([state[i] for i in active]), goals, seed=plan_seed(seed, k))
        except PlanningInputError:
            plans = plan_one_by_one(planner, state, active, plan_seed(seed, k), logs,
                                    None if tasks[0].goal is None else [t.goal for t in tasks])
        for i, plan in zip(list(active), plans):
            log = logs[i]
            if plan is None:
                active.remove(i)
                continue
            for kind, flags in artifact_kinds(plan.states).items():
                log.kinds[kind] = log.kinds.get(kind, False) or bool(np.any(flags))
            log.plan_ms.append(plan.timings.get("total_ms", 0.0))
            if keep_plans:
                log.plans.append(plan)
            # a plan of K knots at stride s covers (K - 1) s steps; the rest of its slot holds the last target
            actions = plan.actions[np.minimum(np.arange(plan_steps), len(plan.actions) - 1)]
            for action in actions[: limit - log.steps]:
                state[i] = sims[i].execute(action)
                log.steps += 1
    for i, (log, sim, task) in enumerate(zip(logs, sims, tasks)):
        log.reward = sim.reward()
        log.order_reward = sim.reward(task.goal.astype(int)) if task.goal is not None else 0
    if progress is not None:
        progress(len(tasks))
    return logs

