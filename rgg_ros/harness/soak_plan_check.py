"""Whether a plan ``rgg bench soak`` received for a valid request is one the node may publish: there,
finite, starting at the request's start, and (closed loop) with torques within the action bounds.
A plan that fails is a *silent wrong plan*: its result said NONE."""
from __future__ import annotations

import numpy as np

from rgg_ros.fuzz.cases import closed_loop_kit   # how a family's plans look (the fuzzer's kits)

START_TOLERANCE = 1e-3     # knot 0 is the start the model was conditioned on (float32 on the wire)
BOUND_TOLERANCE = 1e-6     # float32 rounding of a torque clipped to its bound


def plan_problem(plan, request, domain) -> str | None:
    """What is wrong with ``plan`` (a nav_msgs Path for Maze2D, a JointTrajectory for a closed-loop
    task) for ``request`` (``soak_client.SoakRequest``), or None."""
    if plan is None:
        return "no plan came with the result NONE"
    if domain.closed_loop:
        return _trajectory_problem(plan, np.asarray(request.start, dtype=np.float64), domain)
    return _path_problem(plan, np.asarray(request.start, dtype=np.float64)[:2])


def _path_problem(path, start_xy: np.ndarray) -> str | None:
    if not path.poses:
        return "the plan has no poses"
    xy = np.array([(p.pose.position.x, p.pose.position.y) for p in path.poses], dtype=np.float64)
    if not np.isfinite(xy).all():
        return "a pose of the plan is NaN or inf"
    if np.max(np.abs(xy[0] - start_xy)) > START_TOLERANCE:
        return f"the plan starts at {xy[0].round(4).tolist()}, its start was {start_xy.round(4).tolist()}"
    return None


def _trajectory_problem(trajectory, state: np.ndarray, domain) -> str | None:
    if not trajectory.points:
        return "the plan has no points"
    positions = np.array([list(p.positions) for p in trajectory.points], dtype=np.float64)
    efforts = [list(p.effort) for p in trajectory.points]
    if not np.isfinite(positions).all() or not all(np.isfinite(e).all() for e in efforts):
        return "a planned position or torque is NaN or inf"
    # the state as it went over the wire (float32), as the planner read it
    first, expected = closed_loop_kit(domain).plan_start(state.astype(np.float32).astype(np.float64), positions[0])
    if first.shape != expected.shape or np.max(np.abs(first - expected)) > START_TOLERANCE:
        return f"the plan starts at {np.round(first, 4).tolist()}, its state at {np.round(expected, 4).tolist()}"
    bounds = domain.action_bounds()
    if bounds is not None and efforts and all(len(e) == len(bounds[0]) for e in efforts):
        torques = np.array(efforts, dtype=np.float64)
        low, high = (np.asarray(b, dtype=np.float64) for b in bounds)
        outside = (torques < low - BOUND_TOLERANCE) | (torques > high + BOUND_TOLERANCE)
        if outside.any():
            k, j = map(int, np.argwhere(outside)[0])
            return f"torque {j} at point {k} is {torques[k, j]:.4f}, outside [{low[j]:g}, {high[j]:g}]"
    return None
