"""Rejection with replanning: while a plan's gap exceeds the threshold b, draw it again.

The gap is the one the method has (``Plan.gap``: measured where the method measures it, else the
gap predictor's). A NaN or missing gap is never below b. After ``max_replans`` further draws the
lowest-gap plan seen is kept, and the caller decides whether to serve it (with a warning) or to
refuse. Pure python: the planner node and ``rgg eval`` use the same loop.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

# Replan seeds: attempt a of a request with seed s draws from s + a * REPLAN_SEED_STRIDE, far from
# the seeds of neighbouring requests (the node's fixed seed, the evaluation's per-episode seeds).
REPLAN_SEED_STRIDE = 7_919_351


def replan_seed(seed: int, attempt: int) -> int:
    return (int(seed) + attempt * REPLAN_SEED_STRIDE) % (2**63 - 1)


def accepts(gap: float | None, threshold: float) -> bool:
    """A plan is accepted when its gap is known, finite and at most b."""
    return gap is not None and math.isfinite(gap) and gap <= threshold


@dataclass
class RejectionOutcome:
    plan: object                # the plan to serve (the lowest-gap one when none was accepted)
    attempts: int               # plans drawn, the first included
    accepted: bool              # its gap is at most b
    replan_ms: float = 0.0      # time spent drawing the plans after the first


def plan_with_rejection(plan_fn: Callable[[int], object], seed: int, threshold: float,
                        max_replans: int) -> RejectionOutcome:
    """``plan_fn(seed) -> Plan``; draws up to 1 + max_replans plans until one is accepted."""
    best = plan_fn(seed)
    attempts = 1
    t0 = time.perf_counter()
    while not accepts(best.gap, threshold) and attempts <= max_replans:
        plan = plan_fn(replan_seed(seed, attempts))
        attempts += 1
        if best.gap is None or not math.isfinite(best.gap) or (plan.gap is not None and plan.gap < best.gap):
            best = plan
    return RejectionOutcome(best, attempts, accepts(best.gap, threshold), 1e3 * (time.perf_counter() - t0))
