"""A dataset collected as independent segments, so the segments can be collected side by side.

Segment i of ``chunk_steps`` steps is collected from its own seed (segment 0 from the dataset's
seed itself, segment i > 0 from ``SeedSequence([seed, i])``) and ends with a time-out, so no
episode crosses two segments; the dataset is the segments in order. One segment of every step
(no ``chunk_steps``) is the unsegmented collection, byte for byte. Which process collected a
segment does not change its bytes (``rgg data ... --chunk-steps K --workers N``).
"""
from __future__ import annotations

import numpy as np


def segment_plan(steps: int, chunk_steps: int | None) -> list[tuple[int, int]]:
    """(index, steps) of every segment; the last may be shorter."""
    if chunk_steps is not None and chunk_steps < 1:
        raise ValueError(f"--chunk-steps must be >= 1, got {chunk_steps}")
    size = chunk_steps or steps
    return [(i, min(size, steps - a)) for i, a in enumerate(range(0, steps, size))]


def segment_seed(seed: int, index: int) -> int:
    return int(seed) if index == 0 else int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def join_arrays(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return parts[0] if len(parts) == 1 else {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
