"""Rankings of unguided candidates: by the measured restoration gap (gap-rank), by the gap against
the other candidates (batch-gap), or by the real data manifold (realism, rarity, knn)."""
from __future__ import annotations

from rgg_ros.guidance.ranking import (BATCH_GAP_RANKING, GAP_RANKING, BatchGapRanker, GapRanker,
                                      QualityRanker, fit_real_manifold)
from rgg_ros.methods.selection import CandidateScores, MethodContext, Selection
from rgg_ros.planner_config import gap_rank_config


class RankingSelection(Selection):
    def __init__(self, ranker, measured: bool = False):
        self.ranker = ranker
        self.measured = measured

    def badness(self, x, n_samples: int, scores: CandidateScores):
        if n_samples == 1:   # one candidate needs no ranking (for gap-rank it would cost a restoration)
            return None
        return self.ranker.badness(x, n_samples)


def build(name: str, ctx: MethodContext) -> Selection:
    gap_cfg = ctx.domain.ranking_gap_config()
    if name == GAP_RANKING:
        gap_cfg = gap_rank_config(gap_cfg, ctx.selection)
        knots = ctx.domain.condition_knots(ctx.model_config.knots).values()
        return RankingSelection(GapRanker(ctx.diffusion, gap_cfg, normalizer=ctx.normalizer, condition_knots=knots),
                                measured=True)
    if name == BATCH_GAP_RANKING:
        return RankingSelection(BatchGapRanker(gap_cfg, action_dim=ctx.model_config.action_dim))
    if ctx.load_dataset is None:
        raise ValueError(f"method {name!r} needs the dataset at planning time")
    c = ctx.model_config
    arrays = ctx.load_dataset()
    manifold = fit_real_manifold(arrays, c.knots, c.stride, ctx.normalizer,
                                 sampler=ctx.domain.training_windows(arrays, c), action_dim=c.action_dim)
    return RankingSelection(QualityRanker(manifold, name, c.action_dim))
