"""The RGG paper's locomotion table (Diffuser, RGG, RGG+): D4RL normalized scores, as the paper
reports them. The one place the code quotes them (``scripts/locomotion_table.py`` reads them here)."""
from __future__ import annotations

PAPER_METHODS = ("diffuser", "rgg", "rgg+")
PAPER_SCORES: dict[str, tuple[float, float, float]] = {
    "halfcheetah-medium-expert": (79.8, 90.8, 91.2), "halfcheetah-medium": (44.2, 44.0, 44.2),
    "halfcheetah-medium-replay": (42.2, 41.0, 41.3), "hopper-medium-expert": (107.2, 109.6, 109.9),
    "hopper-medium": (58.5, 82.5, 84.9), "hopper-medium-replay": (96.8, 95.2, 95.8),
    "walker2d-medium-expert": (108.4, 107.8, 107.7), "walker2d-medium": (79.7, 81.7, 82.0),
    "walker2d-medium-replay": (61.2, 78.3, 77.5),
}


def paper_row(env: str) -> dict[str, float] | None:
    """The paper's score per method for ``env``; None for a dataset the paper's table lacks."""
    scores = PAPER_SCORES.get(env)
    return None if scores is None else dict(zip(PAPER_METHODS, scores))
