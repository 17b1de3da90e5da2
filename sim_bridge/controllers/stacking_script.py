"""Scripted pick-and-place demonstrations for block stacking (in place of the reference's
PDDLStream plans).

One move takes a block from where it lies to the top of another in exactly ``move_steps`` control
steps: above the block, down, attach, up, across, down onto the target, release, up. Key poses
come from inverse kinematics (the seed turned towards the key's azimuth, so every solution is of
the same elbow-up family); between keys the joints follow a minimum-jerk profile. A demonstration
of a four-block tower is three such moves, so each 128-step plan of the evaluation corresponds to
one move of the data.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim_bridge.envs.kuka_kinematics import KukaKinematics
from rgg_ros.tasks.stacking_spec import N_BLOCKS, N_JOINTS, block_positions
from sim_bridge.envs.kuka_stacking import KukaStackingEnv

# The arm's posture at the start of every episode: end effector above the base's front, flange down.
HOME = np.array([0.0, 0.23, 0.0, -1.83, 0.0, 1.08, 0.0])
_SEED = np.array([0.0, 0.4, 0.0, -1.5, 0.0, 1.2, 0.0])


@dataclass(frozen=True)
class ScriptConfig:
    """Timing (control steps per phase; they sum to ``move_steps``) and clearances of one move."""

    approach: int = 36
    descend: int = 16
    settle: int = 4
    lift: int = 16
    carry: int = 32
    lower: int = 16
    release: int = 4
    retreat: int = 4
    grasp_clearance: float = 0.09     # end-effector frame above a block's centre when holding it
    place_drop: float = 0.005         # a placed block is let go this high above its rest height
    travel_height: tuple[float, float] = (0.35, 0.5)   # drawn per move
    place_jitter: float = 0.01        # xy noise on where a block is put

    @property
    def move_steps(self) -> int:
        return (self.approach + self.descend + self.settle + self.lift + self.carry + self.lower
                + self.release + self.retreat)


def min_jerk(q0: np.ndarray, q1: np.ndarray, steps: int) -> np.ndarray:
    """(steps, 7): joints from q0 (excluded) to q1 (included) on a minimum-jerk profile."""
    s = np.arange(1, steps + 1) / steps
    w = 10 * s**3 - 15 * s**4 + 6 * s**5
    return q0 + w[:, None] * (q1 - q0)


class StackingScript:
    """Builds one move's joint targets and attach values from the simulator's current state."""

    def __init__(self, cfg: ScriptConfig = ScriptConfig(), kinematics: KukaKinematics | None = None):
        self.cfg = cfg
        self.kin = kinematics or KukaKinematics()

    def solve(self, position) -> np.ndarray:
        seed = _SEED.copy()
        seed[0] = math.atan2(position[1], position[0])
        q = seed
        for _ in range(3):  # IK from a far seed converges in a few restarts
            q = self.kin.inverse(position, q)
        return q

    def move(self, state: np.ndarray, block: int, onto: int, rng: np.random.Generator,
             block_height: float = 0.06) -> tuple[np.ndarray, np.ndarray]:
        """(move_steps, 7) joint targets and (move_steps, 4) attach values that put ``block`` on ``onto``."""
        c = self.cfg
        pos = block_positions(state)
        src, dst = pos[block], pos[onto].copy()
        dst[:2] += rng.uniform(-c.place_jitter, c.place_jitter, 2)
        travel = rng.uniform(*c.travel_height)
        place_z = dst[2] + block_height + c.place_drop + c.grasp_clearance
        keys = [self.solve([src[0], src[1], travel]), self.solve([src[0], src[1], src[2] + c.grasp_clearance]),
                self.solve([dst[0], dst[1], travel]), self.solve([dst[0], dst[1], place_z])]
        above_src, grasp, above_dst, place = keys
        retreat = self.solve([dst[0], dst[1], place_z + 0.05])
        q0 = np.asarray(state[:N_JOINTS], float)
        parts = [min_jerk(q0, above_src, c.approach), min_jerk(above_src, grasp, c.descend),
                 np.repeat(grasp[None], c.settle, 0), min_jerk(grasp, above_src, c.lift),
                 min_jerk(above_src, above_dst, c.carry), min_jerk(above_dst, place, c.lower),
                 np.repeat(place[None], c.release, 0), min_jerk(place, retreat, c.retreat)]
        joints = np.concatenate(parts)
        attach = np.zeros((len(joints), N_BLOCKS))
        held_from = c.approach + c.descend + c.settle - 1       # attach at the end of the settle
        held_to = held_from + 1 + c.lift + c.carry + c.lower + c.release - 1
        attach[held_from:held_to, block] = 1.0
        return joints, attach


def run_tower(env: KukaStackingEnv, script: StackingScript, order, rng: np.random.Generator,
              record) -> None:
    """Build the tower ``order`` (bottom first) in ``env``, calling ``record(state, joints, attach)``
    before every control step."""
    state = env.state()
    for lower, upper in zip(order[:-1], order[1:]):
        joints, attach = script.move(state, int(upper), int(lower), rng, env.cfg.block_height)
        for q, a in zip(joints, attach):
            record(state, q, a)
            state = env.step(q, a)
