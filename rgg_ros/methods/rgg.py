"""RGG (eq. rgg) and RGG+ (eq. rgg+): guide every denoising step with the gap predictor's
gradient (plus the attribution TV for RGG+), then keep the candidate with the lowest predicted gap."""
from __future__ import annotations

import numpy as np

from rgg_ros.guidance.rgg_guidance import RGGGuide
from rgg_ros.methods.selection import CandidateScores, MethodContext, Selection


class RGGSelection(Selection):
    def __init__(self, guide: RGGGuide, lambda_: float, guidance):
        self.guide = guide
        self.lambda_ = lambda_
        self.guidance = guidance

    def badness(self, x, n_samples: int, scores: CandidateScores) -> np.ndarray | None:
        return scores.predicted_gaps

    def describe(self) -> dict:
        return {"lambda": self.lambda_}


def build(name: str, ctx: MethodContext) -> Selection:
    if ctx.gap_predictor is None:
        raise ValueError(f"method {name!r} needs a gap predictor bundle")
    plus = name == "rgg+"
    if plus and ctx.guidance.lambda_ <= 0:
        raise ValueError("method 'rgg+' needs lambda > 0 (lambda 0 is plain 'rgg')")
    if plus and ctx.guidance.grad_at == "denoised":
        raise ValueError("grad_at='denoised' is implemented for RGG only, not RGG+")
    lambda_ = ctx.guidance.lambda_ if plus else 0.0
    return RGGSelection(RGGGuide(ctx.gap_predictor, ctx.guidance, lambda_, ctx.diffusion), lambda_, ctx.guidance)
