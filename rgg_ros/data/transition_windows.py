"""Windows of (action, observation) transitions from a locomotion dataset, and their returns.

Diffuser's locomotion recipe: the dataset is cut into episodes at falls (``terminals``) and
time-outs; a training window is ``horizon`` consecutive rows of [action, observation] (actions
first) inside one episode. The value of a window is the discounted return from its first row to
the end of its episode, with ``termination_penalty`` added to the reward of a fall (Diffuser's
ValueDataset). Deviation: Diffuser also draws windows that run past an episode's end, padded with
zeros; here every window lies inside its episode, so the model never plans zero-padded states.
"""
from __future__ import annotations

import numpy as np

DISCOUNT = 0.997              # the reference value function's discount
TERMINATION_PENALTY = -100.0  # added to the reward of the step that falls


def episode_bounds(terminals: np.ndarray, timeouts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[start, end) row ranges of the episodes: each ends after a fall or a time-out (or the data's end)."""
    n = len(terminals)
    cut = np.flatnonzero(np.asarray(terminals, bool) | np.asarray(timeouts, bool)) + 1
    ends = np.unique(np.concatenate([cut[cut < n], [n]]))
    starts = np.concatenate([[0], ends[:-1]])
    return starts, ends


def discounted_returns(rewards: np.ndarray, terminals: np.ndarray, timeouts: np.ndarray,
                       discount: float = DISCOUNT, termination_penalty: float = TERMINATION_PENALTY) -> np.ndarray:
    """V_i = sum_{k >= i} discount^(k - i) r_k to the end of row i's episode, a fall's reward
    including ``termination_penalty`` (the value target of eq. "value function", Diffuser's)."""
    r = np.asarray(rewards, np.float64) + termination_penalty * np.asarray(terminals, bool)
    out = np.empty_like(r)
    starts, ends = episode_bounds(terminals, timeouts)
    for s, e in zip(starts, ends):
        acc = 0.0
        for k in range(e - 1, s - 1, -1):   # backwards: V_k = r_k + discount V_{k+1}
            acc = r[k] + discount * acc
            out[k] = acc
    return out


class TransitionWindows:
    """Random windows (B, horizon, A + O) of [action, observation] rows inside one episode each."""

    def __init__(self, arrays: dict, horizon: int, discount: float = DISCOUNT,
                 termination_penalty: float = TERMINATION_PENALTY):
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.horizon = int(horizon)
        self.transitions = np.concatenate([np.asarray(arrays["actions"], np.float32),
                                           np.asarray(arrays["observations"], np.float32)], axis=1)
        self.action_dim = int(np.shape(arrays["actions"])[1])
        starts, ends = episode_bounds(arrays["terminals"], arrays["timeouts"])
        first = [np.arange(s, e - self.horizon + 1) for s, e in zip(starts, ends) if e - s >= self.horizon]
        if not first:
            raise ValueError(f"no episode of the dataset is {horizon} steps long")
        self.starts = np.concatenate(first)
        self.values = discounted_returns(arrays["rewards"], arrays["terminals"], arrays["timeouts"],
                                         discount, termination_penalty)[self.starts].astype(np.float32)
        self._offsets = np.arange(self.horizon)

    def __len__(self) -> int:
        return len(self.starts)

    def indices(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        return rng.integers(0, len(self.starts), batch_size)

    def windows(self, idx: np.ndarray) -> np.ndarray:
        return self.transitions[self.starts[idx][:, None] + self._offsets]

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        return self.windows(self.indices(batch_size, rng))
