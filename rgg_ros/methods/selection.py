"""What every method module builds: an optional guide for the sampler and a rule that picks one
of each task's candidates, plus the context a builder reads its resources from."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import torch

from rgg_ros.planner_config import GuidanceConfig, SelectionConfig


@dataclass
class MethodContext:
    """What a method's builder may use: the loaded model and whatever its spec says it needs."""

    diffusion: Any                    # GaussianDiffusion, frozen
    normalizer: Any
    model_config: Any                 # DiffuserConfig
    domain: Any                       # rgg_ros.domains.Domain
    guidance: GuidanceConfig
    bundle: str                       # the diffusion bundle's name or path
    gap_predictor: Any = None
    value_function: Any = None        # J_phi, on a value-guided domain
    base: Any = None                  # the LoadedDiffusion (research methods load their own nets against it)
    load_dataset: Callable[[], dict] | None = None
    selection: SelectionConfig = field(default_factory=SelectionConfig)   # gap-rank's restorations


@dataclass
class CandidateScores:
    """Per-candidate readings the planner has already computed (N = tasks x candidates)."""

    predicted_gaps: np.ndarray | None = None
    values: np.ndarray | None = None          # J(tau^0, 0), where a value function is loaded


class Selection:
    """Keep the first candidate, unguided (Diffuser). Subclasses rank candidates or guide sampling.

    ``badness`` returns (N,) numbers, lower is better, or None for "keep the first"; ``measured``
    says whether badness is a measured restoration gap (then plans carry it as ``measured_gap``);
    ``reads_gaps`` whether it reads the candidates' predicted gaps (else they are not computed:
    the served plan's own gap and attribution are, whatever the method).
    """

    guide = None
    measured = False
    reads_gaps = False

    def badness(self, x: torch.Tensor, n_samples: int, scores: CandidateScores) -> np.ndarray | None:
        return None
