"""What makes a planned stacking trajectory physically impossible: the artifact kinds.

Each check reads a plan's (K, 39) states and flags its transitions (K - 1,): a transition is
flagged when either of its knots shows the problem (joints, arm, overlap), or when what happens
between them is impossible (a block that moves while nothing holds it).

- ``joint_limit``: a planned joint angle beyond the arm's limits;
- ``arm_collision``: an arm link point below the table or inside a block that is not held;
- ``block_overlap``: two planned blocks interpenetrate;
- ``block_drift``: a block that is not attached at either knot moves more than settling allows;
- ``grasp_reach``: a block planned as held lies farther from the planned end effector than a grasp
  reaches (the simulator, as the reference's, attaches a block wherever it is: a plan that holds a
  block out of reach would pull it to the arm).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rgg_ros.tasks.stacking_spec import ATTACH_THRESHOLD, N_BLOCKS, N_JOINTS, attached_flags, block_positions

KINDS = ("joint_limit", "arm_collision", "block_overlap", "block_drift", "grasp_reach")


@dataclass(frozen=True)
class StackingCheckConfig:
    """Tolerances of the artifact checks (metres, radians)."""

    joint_margin: float = 0.01       # beyond a limit by more than this
    table_margin: float = 0.02       # a link point this far below the table surface
    link_radius: float = 0.04        # link points are spheres of this radius against blocks
    overlap: float = 0.75            # blocks closer than this fraction of their size in xy and z
    drift: float = 0.03              # free block displacement between knots (a release drops ~5 mm)
    reach: float = 0.15              # a held block's centre from the end effector (the script holds it at 0.09)
    block_half: tuple[float, float, float] = (0.1, 0.1, 0.03)


def joint_limit_knots(states: np.ndarray, lower: np.ndarray, upper: np.ndarray, cfg: StackingCheckConfig) -> np.ndarray:
    """(..., K) a knot's joints leave their limits."""
    q = states[..., :N_JOINTS]
    return np.any((q < lower - cfg.joint_margin) | (q > upper + cfg.joint_margin), axis=-1)


def arm_collision_knots(states: np.ndarray, links: np.ndarray, cfg: StackingCheckConfig) -> np.ndarray:
    """(K,) a knot's arm link points (K, L, 3) are under the table or inside a free block."""
    below = np.any(links[..., 2] < -cfg.table_margin, axis=-1)
    pos = block_positions(states)                                   # (K, 4, 3)
    free = attached_flags(states) <= ATTACH_THRESHOLD               # (K, 4)
    d = np.abs(links[:, :, None, :] - pos[:, None, :, :])           # (K, L, 4, 3)
    half = np.asarray(cfg.block_half) + cfg.link_radius * 0.5
    inside = np.all(d < half, axis=-1) & free[:, None, :]
    return below | np.any(inside, axis=(-1, -2))


def block_overlap_knots(states: np.ndarray, cfg: StackingCheckConfig) -> np.ndarray:
    """(..., K) two blocks of a knot interpenetrate."""
    pos = block_positions(states)
    d = np.abs(pos[..., :, None, :] - pos[..., None, :, :])
    size = 2 * np.asarray(cfg.block_half) * cfg.overlap
    hit = (np.linalg.norm(d[..., :2], axis=-1) < size[0]) & (d[..., 2] < size[2])
    hit &= ~np.eye(N_BLOCKS, dtype=bool)
    return np.any(hit, axis=(-1, -2))


def block_drift_transitions(states: np.ndarray, cfg: StackingCheckConfig) -> np.ndarray:
    """(..., K - 1) a block moves between two knots while attached at neither."""
    pos = block_positions(states)
    moved = np.linalg.norm(np.diff(pos, axis=-3), axis=-1) > cfg.drift           # (..., K-1, 4)
    att = attached_flags(states) > ATTACH_THRESHOLD
    free = ~att[..., 1:, :] & ~att[..., :-1, :]
    return np.any(moved & free, axis=-1)


def grasp_reach_knots(states: np.ndarray, end_effector: np.ndarray, cfg: StackingCheckConfig) -> np.ndarray:
    """(K,) a knot holds a block whose centre is farther than ``reach`` from the end effector (K, 3)."""
    d = np.linalg.norm(block_positions(states) - end_effector[:, None, :], axis=-1)     # (K, 4)
    return np.any((attached_flags(states) > ATTACH_THRESHOLD) & (d > cfg.reach), axis=-1)


def knot_to_transition(flags: np.ndarray) -> np.ndarray:
    """(..., K) knot flags as (..., K - 1) transition flags (either end)."""
    return flags[..., 1:] | flags[..., :-1]


def artifact_kinds(states: np.ndarray, links: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   cfg: StackingCheckConfig = StackingCheckConfig()) -> dict[str, np.ndarray]:
    """Each kind's (K - 1,) transition flags for one plan (K, 39) with its link points (K, L, 3)."""
    return {"joint_limit": knot_to_transition(joint_limit_knots(states, lower, upper, cfg)),
            "arm_collision": knot_to_transition(arm_collision_knots(states, links, cfg)),
            "block_overlap": knot_to_transition(block_overlap_knots(states, cfg)),
            "block_drift": block_drift_transitions(states, cfg),
            # the last checked link point is the end effector (kuka_kinematics.CHECKED_LINKS ends with it)
            "grasp_reach": knot_to_transition(grasp_reach_knots(states, links[:, -1], cfg))}


# A state the world cannot be in (what a start state is refused for, beside NaN, size and joint
# limits). The data never shows any of these: blocks rest on the table with their centres at
# least 0.019 m up (half height 0.03, pressed into it by 1 cm at most), unit quaternions, attached
# flags 0 or 1, no two blocks' centres closer than 0.048 m.
BELOW_TABLE = 0.02          # m: a block's centre this far below its resting height is in the table
QUATERNION_TOLERANCE = 0.05  # a block's quaternion norm must be 1 within this
FLAG_TOLERANCE = 0.1         # an attached flag must be 0 or 1 within this
FLOAT_TOLERANCE = 0.05       # m: a free block's centre this far above what could carry it is in mid-air


def state_problem(state: np.ndarray, cfg: StackingCheckConfig = StackingCheckConfig()) -> str | None:
    """Why a (39,) stacking state is impossible, naming the block(s), or None."""
    s = np.asarray(state, dtype=np.float64)
    pos, flags = block_positions(s), attached_flags(s)
    for b in range(N_BLOCKS):
        q = s[N_JOINTS + b * 8 + 3:N_JOINTS + b * 8 + 7]
        if abs(float(np.linalg.norm(q)) - 1.0) > QUATERNION_TOLERANCE:
            return (f"block{b}'s orientation (qx qy qz qw {np.round(q, 3).tolist()}) has norm "
                    f"{np.linalg.norm(q):.4g}, not a unit quaternion")
        if pos[b, 2] < cfg.block_half[2] - BELOW_TABLE:
            return (f"block{b}_z = {pos[b, 2]:.4g} m puts the block inside the table (a block resting on it is at "
                    f"{cfg.block_half[2]:.3f} m)")
        if min(abs(flags[b]), abs(flags[b] - 1.0)) > FLAG_TOLERANCE:
            return f"block{b}_attached = {flags[b]:.4g}; it must be 0 (free) or 1 (held)"
    held = np.flatnonzero(flags > 0.5)
    if len(held) > 1:
        return (f"blocks {' and '.join(map(str, held))} are all held (attached = 1): the hand holds one block "
                f"at a time")
    if (problem := floating_block(pos, flags, cfg)) is not None:
        return problem
    # inside each other: centres closer than half a block's thickness, which two rigid blocks cannot be
    # in any orientation (the data's closest pair, one block pressed onto another, is 0.048 m apart;
    # the plans' looser block_overlap check is for artifacts of upright blocks)
    near = min(cfg.block_half)
    dist = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1) + np.eye(N_BLOCKS) * near
    if (dist < near).any():
        i, j = (int(v) for v in np.argwhere(dist < near)[0])
        return (f"blocks {i} and {j} are inside each other (centres {dist[i, j]:.3f} m apart, less than half a "
                f"block's thickness, {near:.2f} m)")
    return None



def floating_block(pos: np.ndarray, flags: np.ndarray, cfg: StackingCheckConfig = StackingCheckConfig()) -> str | None:
    """A free (not held) block whose centre is more than FLOAT_TOLERANCE above the highest support
    under it (the table, or a block whose top face it overlaps), naming it; None otherwise."""
    half = np.asarray(cfg.block_half)
    for b in np.flatnonzero(flags <= 0.5):
        support = half[2]                                   # resting on the table
        for j in range(len(pos)):
            overlaps = np.all(np.abs(pos[j, :2] - pos[b, :2]) < 2 * half[:2])
            if j != b and overlaps and pos[j, 2] < pos[b, 2]:
                support = max(support, pos[j, 2] + 2 * half[2])
        if pos[b, 2] - support > FLOAT_TOLERANCE:
            return (f"block{b} is free (not held) with its centre {pos[b, 2] - support:.3f} m above what could "
                    f"carry it (the table or a block under it, resting at {support:.3f} m): it would be in mid-air")
    return None
