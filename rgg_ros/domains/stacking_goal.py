"""The conditional stacking objective J: the next pair of the goal order, stacked at the plan's end.

The reference guides conditional stacking with a learned, time-conditioned classifier of the 12
ordered block pairs. The state holds every block's position, so the same question has an exact,
differentiable answer (a DEVIATION, named in docs/stacking.md): from the plan's first knot (the
inpainted current state) find the first pair of the goal order that is not yet stacked; J is
minus the squared distance, at the plan's last knot, between its upper block and the spot one
block height above its lower block. J = 0 once the whole order stands. It plugs in where a value
function would (value guidance, and the candidate with the highest J is kept).

It is the default; the reference's design, a learned classifier of the 12 pairs, is built beside
it (``rgg_ros.domains.stacking_pairs``, bundle ``kuka-stacking-pairs``, ``rgg eval
--goal-value``) and measured equal: over 200 episodes (seeds 0-199, the shipped model) Diffuser
scores 14.0 +- 1.5 with the classifier against 13.8 +- 1.4 with this J (paired +0.2 +- 1.9), RGG
13.8 +- 1.6 against 13.0 +- 1.4 (+0.8 +- 1.7), at the same cost per plan. With no gain measured,
the objective that needs no training and no model of its own stays the default (a classifier
reads one plan space and must be retrained beside every diffusion model).
"""
from __future__ import annotations

import numpy as np
import torch

from rgg_ros.tasks.stacking_spec import BLOCK_FIELDS, N_BLOCKS, N_JOINTS, StackingConfig, stacked_on


def next_goal_pair(start: np.ndarray, goals: np.ndarray,
                   task: StackingConfig = StackingConfig()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, done) per row: the first pair of the goal order not stacked at ``start``
    (the task's own criterion, ``kuka_stacking.stacked_on``)."""
    on = stacked_on(start, task)                                 # (B, 4 upper, 4 lower)
    rows = np.arange(len(start))[:, None]
    stacked = on[rows, goals[:, 1:], goals[:, :-1]]              # (B, 3): goal[i + 1] on goal[i]
    done = stacked.all(axis=1)
    first = np.where(done, 0, (~stacked).argmax(axis=1))
    r = rows[:, 0]
    return goals[r, first], goals[r, first + 1], done


class GoalBoundValue(torch.nn.Module):
    """A J over plans in the planner's normalized units whose goal orders are bound per plan
    (``bind_goals``) before each batch; subclasses say how J reads a plan and its next pair."""

    def __init__(self, normalizer, task: StackingConfig = StackingConfig()):
        super().__init__()
        self.center = torch.as_tensor(normalizer._center, dtype=torch.float32)
        self.half_range = torch.as_tensor(normalizer._half_range, dtype=torch.float32)
        self.task = task
        self.goals: torch.Tensor | None = None

    def bind_goals(self, goals) -> None:
        """(B, 4) goal orders, bottom first, one per plan of the next batch."""
        self.goals = torch.as_tensor(np.asarray(goals), dtype=torch.long)

    def world(self, x: torch.Tensor) -> torch.Tensor:
        """The plans in world units."""
        return x * self.half_range + self.center

    def next_pairs(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(lower, upper, done) of each plan: its goal's first pair not stacked at its first knot."""
        if self.goals is None or len(self.goals) != len(x):
            raise ValueError(f"goal orders for {len(x)} plans are needed (bind_goals), got "
                             f"{None if self.goals is None else len(self.goals)}")
        start = self.world(x[:, 0]).detach().numpy()
        return tuple(torch.as_tensor(a) for a in next_goal_pair(start, self.goals.numpy(), self.task))


class GoalPairValue(GoalBoundValue):
    """J(tau, t) for a batch of plans whose goal orders were given by ``bind_goals``."""

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        lower, upper, done = self.next_pairs(x)
        pos = self.world(x)[:, -1, N_JOINTS:].reshape(len(x), N_BLOCKS, BLOCK_FIELDS)[..., :3]
        rows = torch.arange(len(x))
        target = pos[rows, lower] + torch.tensor([0.0, 0.0, self.task.block_height])
        cost = ((pos[rows, upper] - target) ** 2).sum(dim=-1)
        return torch.where(done, torch.zeros_like(cost), -cost)
