"""The newest stamped state a node has received, shared between callback and worker threads."""
from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StampedState:
    state: np.ndarray      # (x, y, vx, vy) for Maze2D; the task's observation otherwise
    frame_id: str
    stamp_ns: int          # the message's header stamp (the time the state was measured)
    source: str            # topic it came from


class LatestState:
    """Keeps the newest state; ``wait_newer`` lets a planner wait for one at least as new as a goal."""

    def __init__(self):
        self._latest: StampedState | None = None
        self._changed = threading.Condition()

    def update(self, state: StampedState) -> None:
        with self._changed:
            self._latest = state
            self._changed.notify_all()

    def latest(self) -> StampedState | None:
        with self._changed:
            return self._latest

    def wait_newer(self, min_stamp_ns: int, timeout_s: float) -> StampedState | None:
        """The newest state once its stamp is >= min_stamp_ns; after the timeout, whatever is newest
        (possibly None, possibly older: the caller decides whether an older state will do)."""
        with self._changed:
            self._changed.wait_for(lambda: self._latest is not None and self._latest.stamp_ns >= min_stamp_ns,
                                   timeout=timeout_s)
            return self._latest

    def clear(self) -> None:
        with self._changed:
            self._latest = None
