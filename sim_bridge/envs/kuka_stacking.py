"""Kuka iiwa block stacking in PyBullet (DIRECT mode, headless), as Diffuser's stacking task: the
simulation of the task ``rgg_ros.tasks.stacking_spec`` lays out (the 39-number state, what counts
as stacked, the score). A control step sets position targets for the joints and the blocks to
attach, then runs ``substeps`` physics steps; a grasp is a fixed constraint between the end
effector and a block, held while the block's attach value is > 0.5 (no gripper is simulated, as
in the reference task)."""
from __future__ import annotations

import math

import numpy as np

from rgg_ros.tasks.stacking_spec import ATTACH_THRESHOLD, EE_LINK, N_BLOCKS, N_JOINTS, STATE_DIM, StackingConfig, block_slice, order_reward, tower_height


class KukaStackingEnv:
    """One PyBullet client with the arm, the table and four blocks."""

    def __init__(self, cfg: StackingConfig = StackingConfig()):
        import pybullet as p
        import pybullet_data

        self.cfg = cfg
        self.p = p
        self.client = p.connect(p.DIRECT)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        self.plane = p.loadURDF("plane.urdf", physicsClientId=self.client)
        self.robot = p.loadURDF("kuka_iiwa/model.urdf", useFixedBase=True, physicsClientId=self.client)
        info = [p.getJointInfo(self.robot, j, physicsClientId=self.client) for j in range(N_JOINTS)]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=cfg.block_half_extents, physicsClientId=self.client)
        colours = [(0.85, 0.2, 0.2, 1), (0.2, 0.6, 0.9, 1), (0.25, 0.75, 0.3, 1), (0.95, 0.8, 0.2, 1)]
        self.blocks = []
        for b in range(N_BLOCKS):
            visual = p.createVisualShape(p.GEOM_BOX, halfExtents=cfg.block_half_extents, rgbaColor=colours[b],
                                         physicsClientId=self.client)
            self.blocks.append(p.createMultiBody(cfg.block_mass, shape, visual, [b, 0, 1], physicsClientId=self.client))
        self.constraints: dict[int, int] = {}
        self.t = 0
        self.goal_order: np.ndarray | None = None

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int, joints: np.ndarray | None = None) -> np.ndarray:
        """Place the blocks at random angles on the placement circle; the arm at ``joints`` (zeros)."""
        p, c = self.p, self.client
        rng = np.random.default_rng(seed)
        for cid in self.constraints.values():
            p.removeConstraint(cid, physicsClientId=c)
        self.constraints = {}
        q = np.zeros(N_JOINTS) if joints is None else np.asarray(joints, float)
        for j in range(N_JOINTS):
            p.resetJointState(self.robot, j, q[j], 0.0, physicsClientId=c)
        for b, angle in enumerate(self.draw_angles(rng)):
            r = self.cfg.placement_radius
            yaw = rng.uniform(-math.pi, math.pi)
            pos = [r * math.cos(angle), r * math.sin(angle), self.cfg.block_half_extents[2]]
            p.resetBasePositionAndOrientation(self.blocks[b], pos, p.getQuaternionFromEuler([0, 0, yaw]),
                                              physicsClientId=c)
            p.resetBaseVelocity(self.blocks[b], [0, 0, 0], [0, 0, 0], physicsClientId=c)
        self.goal_order = rng.permutation(N_BLOCKS)
        self.hold(q)
        self.t = 0
        return self.state()

    def draw_angles(self, rng: np.random.Generator) -> np.ndarray:
        """Four angles on the placement circle whose blocks do not overlap (whatever their yaw)."""
        diag = 2 * math.hypot(*self.cfg.block_half_extents[:2]) + self.cfg.min_block_gap
        min_sep = 2 * math.asin(min(1.0, diag / (2 * self.cfg.placement_radius)))
        while True:
            a = rng.uniform(-math.pi, math.pi, N_BLOCKS)
            d = np.abs((a[:, None] - a[None, :] + math.pi) % (2 * math.pi) - math.pi)
            if np.all(d[~np.eye(N_BLOCKS, dtype=bool)] > min_sep):
                return a

    def hold(self, joints: np.ndarray) -> None:
        """Position targets at ``joints`` without stepping (after a reset)."""
        self.p.setJointMotorControlArray(self.robot, list(range(N_JOINTS)), self.p.POSITION_CONTROL,
                                         targetPositions=list(joints), forces=[self.cfg.joint_force] * N_JOINTS,
                                         physicsClientId=self.client)

    def step(self, joint_targets: np.ndarray, attach: np.ndarray) -> np.ndarray:
        """One control step: joint position targets (7,), attach values (4,); the new state."""
        q = np.clip(np.asarray(joint_targets, float), self.lower, self.upper)
        self.set_attachments(np.asarray(attach, float) > ATTACH_THRESHOLD)
        self.hold(q)
        for _ in range(self.cfg.substeps):
            self.p.stepSimulation(physicsClientId=self.client)
        self.t += 1
        return self.state()

    def set_attachments(self, want: np.ndarray) -> None:
        """Create or remove the fixed constraints so that exactly the ``want`` blocks are held."""
        p, c = self.p, self.client
        for b in range(N_BLOCKS):
            if want[b] and b not in self.constraints:
                ee_pos, ee_orn = p.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True,
                                                physicsClientId=c)[4:6]
                pos, orn = p.getBasePositionAndOrientation(self.blocks[b], physicsClientId=c)
                inv_pos, inv_orn = p.invertTransform(ee_pos, ee_orn)
                rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, pos, orn)
                self.constraints[b] = p.createConstraint(
                    self.robot, EE_LINK, self.blocks[b], -1, p.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0],
                    parentFrameOrientation=rel_orn, physicsClientId=c)
            elif not want[b] and b in self.constraints:
                p.removeConstraint(self.constraints.pop(b), physicsClientId=c)

    # ------------------------------------------------------------------ readings
    def joints(self) -> np.ndarray:
        return np.array([s[0] for s in self.p.getJointStates(self.robot, list(range(N_JOINTS)),
                                                              physicsClientId=self.client)])

    def state(self) -> np.ndarray:
        s = np.empty(STATE_DIM, np.float32)
        s[:N_JOINTS] = self.joints()
        for b, body in enumerate(self.blocks):
            pos, orn = self.p.getBasePositionAndOrientation(body, physicsClientId=self.client)
            s[block_slice(b, "pos")] = pos
            s[block_slice(b, "quat")] = orn
            s[block_slice(b, "attached")] = float(b in self.constraints)
        return s

    def end_effector(self) -> tuple[np.ndarray, np.ndarray]:
        """The end effector's world position and quaternion."""
        pos, orn = self.p.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True,
                                       physicsClientId=self.client)[4:6]
        return np.array(pos), np.array(orn)

    def reward(self, goal_order=None) -> int:
        """Unconditional (tower height) or, given ``goal_order``, conditional reward of now."""
        s = self.state()
        return tower_height(s, self.cfg) if goal_order is None else order_reward(s, goal_order, self.cfg)

    def close(self) -> None:
        if self.client is not None:
            self.p.disconnect(physicsClientId=self.client)
            self.client = None
