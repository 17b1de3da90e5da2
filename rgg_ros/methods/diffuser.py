"""Diffuser. Without a value function (Maze2D) it draws unguided samples and, having no criterion
to choose among them, keeps the first. On a value domain (locomotion) it is the reference
value-guided Diffuser: every denoising step is guided by grad J (``ValueGuide``) and the candidate
with the highest J is kept."""
from __future__ import annotations

import numpy as np

from rgg_ros.guidance.value_guidance import ValueGuide
from rgg_ros.methods.selection import CandidateScores, MethodContext, Selection


class ValueSelection(Selection):
    """Value-guided sampling, the candidate with the highest J(tau^0, 0) kept."""

    def __init__(self, guide: ValueGuide):
        self.guide = guide

    def badness(self, x, n_samples: int, scores: CandidateScores) -> np.ndarray | None:
        return None if scores.values is None else -scores.values


def build(name: str, ctx: MethodContext) -> Selection:
    if ctx.value_function is None:
        return Selection()
    return ValueSelection(ValueGuide(ctx.value_function, ctx.guidance))
