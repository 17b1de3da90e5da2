"""RGG (eq. rgg) and RGG+ (eq. rgg+): guide every denoising step with the gap predictor's
gradient (plus the attribution TV for RGG+), then keep the candidate with the lowest predicted gap.
On a value domain the objective is J - beta G (J the value function), and the candidate with the
highest J - beta G is kept."""
from __future__ import annotations

import numpy as np

from rgg_ros.guidance.rgg_guidance import RGGGuide, rgg_objective
from rgg_ros.methods.selection import CandidateScores, MethodContext, Selection


class RGGSelection(Selection):
    reads_gaps = True    # the pick: lowest G, or highest J - beta G

    def __init__(self, guide: RGGGuide, lambda_: float, guidance):
        self.guide = guide
        self.lambda_ = lambda_
        self.guidance = guidance

    def badness(self, x, n_samples: int, scores: CandidateScores) -> np.ndarray | None:
        if scores.values is None or scores.predicted_gaps is None:
            return scores.predicted_gaps
        return -rgg_objective(scores.predicted_gaps, self.guidance.beta, scores.values)  # -(J - beta G)


def build(name: str, ctx: MethodContext) -> Selection:
    if ctx.gap_predictor is None:
        raise ValueError(f"method {name!r} needs a gap predictor bundle")
    plus = name == "rgg+"
    if plus and ctx.guidance.lambda_ <= 0:
        raise ValueError("method 'rgg+' needs lambda > 0 (lambda 0 is plain 'rgg')")
    if plus and ctx.guidance.grad_at == "denoised":
        raise ValueError("grad_at='denoised' is implemented for RGG only, not RGG+")
    lambda_ = ctx.guidance.lambda_ if plus else 0.0
    guide = RGGGuide(ctx.gap_predictor, ctx.guidance, lambda_, ctx.diffusion, value_function=ctx.value_function)
    return RGGSelection(guide, lambda_, ctx.guidance)
