"""The memory a planner will need, read from its bundles' validated configs and its PlannerConfig
before any network is built (``rgg_ros.memory_estimate`` does the counting), and the budget a
built planner checks each plan's batch against."""
from __future__ import annotations

from dataclasses import dataclass, replace

from rgg_ros.memory_estimate import (HeadShape, MemoryEstimate, MemoryLimitError, UNetShape, Workload, check_memory,
                                     estimate_memory)
from rgg_ros.methods.registry import GAP_PREDICTOR, VALUE_FUNCTION, candidates_for, method_spec
from rgg_ros.planner_config import PlannerConfig, gap_rank_config


def unet_shape(model: dict, knots: int | None = None, transition_dim: int | None = None) -> UNetShape:
    """The U-Net of a Diffuser bundle's ``model`` section (or a value bundle's, given its plan size)."""
    u = model["unet"]
    if knots is None:
        knots = model["horizon"] // model["stride"]
    if transition_dim is None:
        transition_dim = model["observation_dim"] + model["action_dim"]
    return UNetShape(knots=knots, transition_dim=transition_dim, dim=u["dim"], dim_mults=tuple(u["dim_mults"]),
                     kernel_size=u["kernel_size"])


def head_shape(section: dict) -> HeadShape:
    """A gap predictor's ``model.gap_predictor`` or a value bundle's ``model.value_function``."""
    return HeadShape(mid_divisors=tuple(section["mid_divisors"]), head_hidden_div=section["head_hidden_div"])


def planner_workload(model: dict, config: PlannerConfig, domain, gap_model: dict | None = None,
                     value_model: dict | None = None) -> tuple[UNetShape, Workload]:
    """What planning with ``config`` runs on this model: ``gap_model`` / ``value_model`` are the
    ``model`` sections of the gap predictor and value function bundles it loads (None: none)."""
    shape = unet_shape(model)
    spec = method_spec(config.method)
    needs = spec.needs_on(domain.value_guided)
    gap = head_shape(gap_model["gap_predictor"]) if gap_model is not None else None
    value = None
    if value_model is not None:
        value = (unet_shape(value_model, value_model["horizon"], value_model["transition_dim"]),
                 head_shape(value_model["value_function"]))
    candidates = candidates_for(config.method, config.selection.n_samples)
    restorations, chunk = 0, 512
    if config.method == "gap-rank" and candidates > 1:
        gap_cfg = gap_rank_config(domain.ranking_gap_config(), config.selection)
        restorations, chunk = gap_cfg.n_samples, gap_cfg.chunk_size
    guided_by_gap = spec.guided and GAP_PREDICTOR in needs
    work = Workload(candidates=candidates, guide_gap=guided_by_gap and gap is not None,
                    guide_value=VALUE_FUNCTION in needs and value is not None,
                    second_order=config.method == "rgg+" and config.guidance.tv_mode == "exact",
                    guide_through_denoiser=guided_by_gap and config.guidance.grad_at == "denoised",
                    restorations=restorations, restoration_chunk=chunk, gap_net=gap, value_net=value)
    return shape, work


@dataclass(frozen=True)
class MemoryBudget:
    """A built planner's limit: each plan's batch (tasks x candidates) is estimated before it is drawn."""

    shape: UNetShape
    work: Workload
    limit_mb: float
    what: str

    def estimate(self, batch: int | None = None) -> MemoryEstimate:
        return estimate_memory(self.shape, self.work if batch is None else replace(self.work, candidates=batch))

    def check(self, batch: int | None = None) -> MemoryEstimate:
        """The estimate for ``batch`` plans drawn together; MemoryLimitError above the limit."""
        found = self.estimate(batch)
        n = self.work.candidates if batch is None else batch
        check_memory(found, self.limit_mb, f"{self.what} with {n} candidates of {self.shape.knots} knots")
        return found


__all__ = ["MemoryBudget", "MemoryLimitError", "head_shape", "planner_workload", "unet_shape"]
