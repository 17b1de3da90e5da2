"""DG, discriminator guidance (the paper's appendix baseline): guide with a real-vs-generated
classifier's logit and keep the candidate it finds most real. Needs a ``<bundle>-dg`` bundle."""
from __future__ import annotations

import numpy as np
import torch

from rgg_ros.research.discriminator_guidance import DiscriminatorGuide
from rgg_ros.guidance.gap_bundle import DISCRIMINATOR_KIND, default_discriminator_bundle, load_gap_predictor
from rgg_ros.methods.registry import DISCRIMINATOR, MethodSpec
from rgg_ros.methods.selection import CandidateScores, MethodContext, Selection

# A plugin of the method registry (setup.py's ``rgg_ros.methods`` entry points): the product never
# imports research, so the registry loads this row by name when ``dg`` is asked for.
SPEC = MethodSpec("dg", __name__, "discriminator guidance (research baseline)", needs=frozenset({DISCRIMINATOR}),
                  served=False, guided=True)


class DiscriminatorSelection(Selection):
    def __init__(self, discriminator, guide: DiscriminatorGuide):
        self.discriminator = discriminator
        self.guide = guide

    def badness(self, x, n_candidates: int, scores: CandidateScores) -> np.ndarray:
        with torch.no_grad():
            return -self.discriminator(x, torch.zeros(len(x), dtype=torch.long)).numpy().astype(np.float64)


def build(name: str, ctx: MethodContext) -> Selection:
    disc, _ = load_gap_predictor(default_discriminator_bundle(ctx.bundle), ctx.base, kind=DISCRIMINATOR_KIND)
    g = ctx.guidance
    return DiscriminatorSelection(disc, DiscriminatorGuide(disc, g.alpha, g.n_guide_steps, g.t_stopgrad))
