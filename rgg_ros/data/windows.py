"""Goal-conditioned trajectory windows from a Maze2D dataset (Diffuser's maze2d recipe, strided).

Diffuser cuts maze2d data into episodes wherever the expert's goal changes and trains on windows
inside those episodes. We do the same, with two choices the paper leaves open:

- temporal stride: a window holds ``knots`` states spaced ``stride`` simulator steps apart, so a
  96-knot window with stride 4 covers Diffuser's 384-step Large horizon (DEVIATION, for CPU cost);
- padding: a window that runs past the end of a segment that ended on arrival is padded with the
  arrival position at zero velocity, so the model learns "reach the goal, then stay", which is
  what the planner's goal condition [x, y, 0, 0] asks for. Segments cut by a reset are never
  padded (windows must fit inside them).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Segments:
    """Goal segments of a dataset: [start, end) row ranges and whether each ended on arrival."""

    starts: np.ndarray
    ends: np.ndarray
    arrived: np.ndarray


def goal_segments(goals: np.ndarray, timeouts: np.ndarray) -> Segments:
    """Cut wherever the recorded goal changes (an arrival) or a timeout flag ends an episode."""
    n = len(goals)
    changed = np.any(goals[1:] != goals[:-1], axis=1)
    cut_after = changed | timeouts[:-1]
    ends = np.concatenate([np.flatnonzero(cut_after) + 1, [n]])
    starts = np.concatenate([[0], ends[:-1]])
    # A goal change without a timeout at that row means the expert arrived there.
    arrived = np.concatenate([changed & ~timeouts[:-1], [False]])[ends - 1]
    return Segments(starts, ends, arrived)


class WindowSampler:
    """Draws random strided windows (B, knots, obs_dim) from the segments of a dataset."""

    def __init__(self, observations: np.ndarray, goals: np.ndarray, timeouts: np.ndarray,
                 knots: int, stride: int, min_real_knots: int = 2):
        if knots < 2 or stride < 1:
            raise ValueError(f"need knots >= 2 and stride >= 1, got knots={knots}, stride={stride}")
        self.observations = np.asarray(observations, dtype=np.float32)
        self.knots, self.stride = int(knots), int(stride)
        seg = goal_segments(np.asarray(goals), np.asarray(timeouts, dtype=bool))
        span = (self.knots - 1) * self.stride  # steps between the first and the last knot
        starts, seg_end = [], []
        for s, e, arrived in zip(seg.starts, seg.ends, seg.arrived):
            last_start = (e - 1 - (min_real_knots - 1) * self.stride) if arrived else (e - 1 - span)
            if last_start >= s:
                idx = np.arange(s, last_start + 1)
                starts.append(idx)
                seg_end.append(np.full(len(idx), e - 1))
        if not starts:
            raise ValueError(f"no window of {knots} knots x stride {stride} fits in the dataset")
        self.starts = np.concatenate(starts)
        self.last_row = np.concatenate(seg_end)  # last row of each window's segment
        self.segments = seg

    def __len__(self) -> int:
        return len(self.starts)

    def windows(self, which: np.ndarray) -> np.ndarray:
        """The windows starting at ``self.starts[which]``, padded past their segment's end."""
        rows = self.starts[which, None] + self.stride * np.arange(self.knots)[None, :]
        past_end = rows > self.last_row[which, None]
        rows = np.minimum(rows, self.last_row[which, None])
        out = self.observations[rows]
        out[..., 2:][past_end] = 0.0  # padded knots: arrival position at rest
        return out

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        return self.windows(rng.integers(0, len(self.starts), size=batch_size))
