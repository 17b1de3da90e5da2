"""Episodes (Minari's: N + 1 observations, N actions) as rows (D4RL's: N of each, ends flagged)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Episode:
    observations: np.ndarray          # (N + 1, O): the last is the state the episode ended in
    actions: np.ndarray               # (N, A)
    rewards: np.ndarray               # (N,)
    terminations: np.ndarray          # (N,) bool
    truncations: np.ndarray           # (N,) bool
    goals: np.ndarray | None = None   # (N + 1, 2) Maze2D's desired goal, where there is one


def check_episode(ep: Episode, index: int, where: str) -> None:
    """One episode's shapes and end flags; a flag before the last step is a malformed episode."""
    n = len(ep.actions)
    if n == 0:
        raise ValueError(f"{where}: episode {index} has no steps")
    if len(ep.observations) != n + 1:
        raise ValueError(f"{where}: episode {index} has {len(ep.observations)} observations for {n} actions "
                         f"(expected {n + 1}: the final state too)")
    for name in ("rewards", "terminations", "truncations"):
        if len(getattr(ep, name)) != n:
            raise ValueError(f"{where}: episode {index} has {len(getattr(ep, name))} {name} for {n} actions")
    ends = np.flatnonzero(np.asarray(ep.terminations, bool) | np.asarray(ep.truncations, bool))
    if len(ends) and ends[0] != n - 1:
        raise ValueError(f"{where}: episode {index} ends at step {int(ends[0])} but runs to step {n - 1}")


def episodes_to_rows(episodes, where: str, with_goals: bool = False) -> dict[str, np.ndarray]:
    """D4RL rows of ``episodes``: a fall is a terminal, a time limit a time-out; an episode that
    ends in neither (a collection cut short) is closed with a time-out, so its boundary is kept."""
    parts: dict[str, list] = {k: [] for k in ("observations", "actions", "rewards", "terminals", "timeouts",
                                              "next_observations", "infos/goal")}
    count = 0
    for i, ep in enumerate(episodes):
        check_episode(ep, i, where)
        term = np.asarray(ep.terminations, bool)
        trunc = np.asarray(ep.truncations, bool) & ~term
        trunc[-1] |= not term[-1]
        parts["observations"].append(ep.observations[:-1])
        parts["next_observations"].append(ep.observations[1:])
        parts["actions"].append(ep.actions)
        parts["rewards"].append(np.asarray(ep.rewards, np.float64).reshape(-1))
        parts["terminals"].append(term)
        parts["timeouts"].append(trunc)
        if with_goals:
            if ep.goals is None:
                raise ValueError(f"{where}: episode {i} has no desired goals")
            parts["infos/goal"].append(ep.goals[:-1])
        count += 1
    if count == 0:
        raise ValueError(f"{where}: the dataset holds no episodes")
    if not with_goals:
        parts.pop("infos/goal")
    return {k: np.concatenate(v) for k, v in parts.items()}
