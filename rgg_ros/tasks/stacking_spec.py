"""Kuka iiwa block stacking, the task as numbers (no simulator): the 39-number state, its fields,
what counts as stacked and the score; the PyBullet simulation is ``sim_bridge.envs.kuka_stacking``.

Four 0.2 x 0.2 x 0.06 blocks lie on the table (the ground plane) at radius 0.6 around the arm's
base, at random angles without overlap. The state is 39 numbers: the 7 joint angles, then per
block its position (3), quaternion (4, x y z w) and attached flag (1, > 0.5 while it is held).

Score: a block is stacked on another when their xy distance is < 0.2, the upper one is more than
0.05 higher, and neither is attached. Unconditional reward: the height of the tallest tower (in
blocks above the lowest, at most 3). Conditional reward: +1 for each adjacent pair of the goal
order (goal[i + 1] on goal[i]) that is stacked. Score = reward / 3 in percent. The reference code
tests the upper block's attached flag twice where it means the lower one's; here both are tested.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ENVS = ("kuka-stacking", "kuka-stacking-conditional")   # any tower; a goal order of blocks
N_JOINTS = 7
N_BLOCKS = 4
BLOCK_FIELDS = 8  # position 3, quaternion 4, attached 1
STATE_DIM = N_JOINTS + N_BLOCKS * BLOCK_FIELDS
EE_LINK = 6
ATTACH_THRESHOLD = 0.5
REWARD_MAX = N_BLOCKS - 1


@dataclass(frozen=True)
class StackingConfig:
    """The task's geometry and timing (the reference stacking environment's values)."""

    block_half_extents: tuple[float, float, float] = (0.1, 0.1, 0.03)
    block_mass: float = 0.2
    placement_radius: float = 0.6
    substeps: int = 10               # physics steps per control step (240 Hz physics)
    episode_steps: int = 384
    stack_xy: float = 0.2            # xy distance under which one block is on another
    stack_dz: float = 0.05           # height difference over which one block is above another
    joint_force: float = 300.0       # position-control force limit per joint (the URDF's effort)
    min_block_gap: float = 0.05      # extra clearance between blocks when placing them

    @property
    def block_height(self) -> float:
        return 2 * self.block_half_extents[2]


def state_names() -> tuple[str, ...]:
    """One name per state dimension."""
    names = [f"joint_{j + 1}" for j in range(N_JOINTS)]
    for b in range(N_BLOCKS):
        names += [f"block{b}_{f}" for f in ("x", "y", "z", "qx", "qy", "qz", "qw", "attached")]
    return tuple(names)


def block_slice(b: int, field: str = "all") -> slice:
    """The state columns of block ``b`` (``field``: all, pos, quat, attached)."""
    start = N_JOINTS + b * BLOCK_FIELDS
    return {"all": slice(start, start + 8), "pos": slice(start, start + 3),
            "quat": slice(start + 3, start + 7), "attached": slice(start + 7, start + 8)}[field]


def block_positions(states: np.ndarray) -> np.ndarray:
    """(..., 4, 3) block positions of (..., 39) states."""
    s = np.asarray(states)
    return np.stack([s[..., block_slice(b, "pos")] for b in range(N_BLOCKS)], axis=-2)


def attached_flags(states: np.ndarray) -> np.ndarray:
    """(..., 4) attached values of (..., 39) states."""
    s = np.asarray(states)
    return np.stack([s[..., block_slice(b, "attached")][..., 0] for b in range(N_BLOCKS)], axis=-1)


def stacked_on(states: np.ndarray, cfg: StackingConfig = StackingConfig()) -> np.ndarray:
    """(..., 4, 4) bool: block i rests on block j (upper i, lower j)."""
    pos = block_positions(states)
    free = attached_flags(states) <= ATTACH_THRESHOLD
    d = pos[..., :, None, :] - pos[..., None, :, :]
    xy = np.linalg.norm(d[..., :2], axis=-1)
    on = (xy < cfg.stack_xy) & (d[..., 2] > cfg.stack_dz) & free[..., :, None] & free[..., None, :]
    on &= ~np.eye(N_BLOCKS, dtype=bool)
    return on


def tower_height(states: np.ndarray, cfg: StackingConfig = StackingConfig()) -> int:
    """The unconditional reward of one state: blocks in the tallest chain of 'rests on', minus one."""
    on = stacked_on(states, cfg)
    depth = {}

    def height(i: int, seen: frozenset) -> int:  # longest chain below block i
        if i in depth:
            return depth[i]
        below = [j for j in range(N_BLOCKS) if on[i, j] and j not in seen]
        h = 0 if not below else 1 + max(height(j, seen | {j}) for j in below)
        depth[i] = h
        return h

    return max(height(i, frozenset({i})) for i in range(N_BLOCKS))


def order_reward(states: np.ndarray, goal_order, cfg: StackingConfig = StackingConfig()) -> int:
    """The conditional reward: adjacent pairs of ``goal_order`` (bottom first) that are stacked."""
    on = stacked_on(states, cfg)
    order = [int(b) for b in goal_order]
    return int(sum(on[order[i + 1], order[i]] for i in range(len(order) - 1)))


def stacking_score(reward: float) -> float:
    """Reward as a percentage of the most a 4-block tower can gain (3)."""
    return 100.0 * reward / REWARD_MAX
