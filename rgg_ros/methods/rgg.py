"""RGG (eq. rgg) and RGG+ (eq. rgg+): guide every denoising step with the gap predictor's
gradient (plus the attribution TV for RGG+), then keep the candidate the official code keeps: the
lowest -J + beta G + lambda TV of the finished plan (J the value function on a value domain, else
0; lambda 0 for RGG). ``pick="gap_and_value"`` leaves lambda TV out of the pick."""
from __future__ import annotations

import numpy as np

from rgg_ros.guidance.rgg_guidance import RGGGuide, rgg_objective, rgg_plus_objective
from rgg_ros.methods.selection import CandidateScores, MethodContext, Selection


class RGGSelection(Selection):
    reads_gaps = True    # the pick: lowest G, or highest J - beta G

    def __init__(self, guide: RGGGuide, lambda_: float, guidance, condition_knots=()):
        self.guide = guide
        self.lambda_ = lambda_
        self.guidance = guidance
        self.condition_knots = tuple(condition_knots)   # the inpainted knots (for tv_knots "free")

    def badness(self, x, n_samples: int, scores: CandidateScores) -> np.ndarray | None:
        gaps = scores.predicted_gaps
        if gaps is None:
            return None
        if self.lambda_ > 0 and self.guidance.pick == "objective":
            tv = self.guide.attribution_tv_of_plans(x, self.condition_knots).numpy().astype(np.float64)
            return -rgg_plus_objective(gaps, tv, self.guidance.beta, self.lambda_, scores.values)
        if scores.values is None:
            return gaps
        return -rgg_objective(gaps, self.guidance.beta, scores.values)  # -(J - beta G)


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
    knots = ctx.domain.condition_knots(ctx.model_config.knots).values()
    return RGGSelection(guide, lambda_, ctx.guidance, knots)
