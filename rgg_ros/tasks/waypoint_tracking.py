"""Waypoint tracking: per-step waypoints between strided plan knots and Diffuser's maze2d controller (numpy only)."""
from __future__ import annotations

import numpy as np


def interpolate_waypoints(knots: np.ndarray, stride: int) -> np.ndarray:
    """Per-step waypoints between strided knots: knot h sits at step h * stride, linear between."""
    knots = np.asarray(knots, dtype=np.float64)
    if stride == 1:
        return knots.copy()
    steps = np.arange((len(knots) - 1) * stride + 1)
    return np.stack([np.interp(steps, np.arange(len(knots)) * stride, knots[:, d])
                     for d in range(knots.shape[1])], axis=1)


def diffuser_action(state: np.ndarray, waypoint: np.ndarray) -> np.ndarray:
    """Diffuser's maze2d controller: a = (wp_xy - s_xy) + (wp_v - s_v), clipped to [-1, 1]."""
    return np.clip((waypoint[:2] - state[:2]) + (waypoint[2:4] - state[2:4]), -1.0, 1.0)


def controller_actions(waypoints: np.ndarray) -> np.ndarray:
    """The actions Diffuser's controller would send if the ball tracked the waypoints exactly."""
    return np.clip(np.diff(waypoints[:, :2], axis=0) + np.diff(waypoints[:, 2:4], axis=0), -1.0, 1.0)


def waypoint_at(waypoints: np.ndarray, t: int) -> np.ndarray:
    """The waypoint for step t: the next planned state, or the last one at rest once it runs out."""
    if t + 1 < len(waypoints):
        return waypoints[t + 1]
    last = waypoints[-1].copy()
    last[2:] = 0.0
    return last
