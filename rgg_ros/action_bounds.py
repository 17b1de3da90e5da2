"""Planned actions held to the robot's action bounds: a value outside them is clipped, counted, and
said in the plan's result, so no published plan asks an actuator for more than it can give.

A diffusion model samples actions from a Gaussian-normalized space with no bound, so a plan can
carry a torque of 1.27 where the motor's range is [-1, 1]; a simulator would clamp it silently
(MuJoCo's ctrlrange), a driver might not. Clipping keeps what is executed what a simulator
executes; the count makes the plan's excess visible (an artifact of its own kind).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ClippedActions:
    actions: np.ndarray      # (steps, A) within the bounds
    clipped: int             # action values that were outside
    excess: float            # the largest distance outside the bounds (0 when none)


def clip_to_bounds(actions: np.ndarray | None, bounds: tuple[np.ndarray, np.ndarray] | None) -> ClippedActions | None:
    """``actions`` clipped to ``bounds`` (low, high), each broadcast over the action's last axis;
    None for a plan without actions; the actions unchanged where the domain has no bounds."""
    if actions is None:
        return None
    if bounds is None:
        return ClippedActions(actions, 0, 0.0)
    low, high = (np.asarray(b, dtype=np.float64) for b in bounds)
    excess = np.maximum(low - actions, 0.0) + np.maximum(actions - high, 0.0)
    outside = excess > 0
    return ClippedActions(np.clip(actions, low, high), int(outside.sum()),
                          float(excess.max()) if outside.any() else 0.0)
