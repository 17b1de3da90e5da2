"""Pair two streams of stamped messages by their stamps (pure Python: no ROS graph).

A state that arrives in two messages (a robot driver's joint_states, a perception node's block
poses) is one state only where both halves were measured at the same time. ``StampSynchronizer``
keeps the newest few messages of each stream and emits a pair as soon as the second half of a
stamp arrives: the newest pair whose stamps are equal or at most ``tolerance_ns`` apart, stamped
with the first stream's stamp. Each stamp is emitted once, never one older than the last emitted
(messages repeated while a simulator waits cost nothing); a message without its partner waits.
"""
from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass
from typing import Any

# How many messages of each stream wait for their partner: a robot driver at 1 kHz beside a
# camera at 30 Hz needs a few dozen; our simulator publishes both halves of a stamp together.
DEFAULT_DEPTH = 64


@dataclass(frozen=True)
class StampedPair:
    stamp_ns: int       # the first stream's stamp
    first: Any
    second: Any


class StampSynchronizer:
    def __init__(self, tolerance_ns: int = 0, depth: int = DEFAULT_DEPTH):
        if tolerance_ns < 0:
            raise ValueError(f"stamp tolerance {tolerance_ns} ns: must not be negative")
        if depth < 1:
            raise ValueError(f"synchronizer depth {depth}: must be at least 1")
        self.tolerance_ns = int(tolerance_ns)
        self._waiting = (deque(maxlen=depth), deque(maxlen=depth))   # (stamp_ns, msg), oldest first
        self._last_ns: int | None = None
        self._lock = threading.Lock()

    def add_first(self, stamp_ns: int, msg) -> StampedPair | None:
        return self._add(0, int(stamp_ns), msg)

    def add_second(self, stamp_ns: int, msg) -> StampedPair | None:
        return self._add(1, int(stamp_ns), msg)

    def clear(self) -> None:
        with self._lock:
            for waiting in self._waiting:
                waiting.clear()
            self._last_ns = None

    def _add(self, side: int, stamp_ns: int, msg) -> StampedPair | None:
        with self._lock:
            if self._last_ns is not None and stamp_ns <= self._last_ns:
                return None        # already paired, or older than a pair already out
            partners = self._waiting[1 - side]
            close = [(abs(s - stamp_ns), -s, m) for s, m in partners if abs(s - stamp_ns) <= self.tolerance_ns]
            if not close:
                self._waiting[side].append((stamp_ns, msg))
                return None
            _, minus_stamp, partner = min(close, key=lambda c: (c[0], c[1]))
            first, second = (msg, partner) if side == 0 else (partner, msg)
            first_ns = stamp_ns if side == 0 else -minus_stamp
            self._last_ns = max(stamp_ns, -minus_stamp)
            for waiting in self._waiting:     # what is not newer than this pair can never pair again
                kept = [(s, m) for s, m in waiting if s > self._last_ns]
                waiting.clear()
                waiting.extend(kept)
            return StampedPair(first_ns, first, second)
