"""Forward and inverse kinematics of the Kuka iiwa, on a PyBullet client of its own.

The planner's checks and the ROS end-effector path need link positions of *planned* joints
without disturbing a running simulation, so this keeps a second, physics-free DIRECT client with
the arm alone.
"""
from __future__ import annotations

import numpy as np

from rgg_ros.tasks.stacking_spec import EE_LINK, N_JOINTS

# Link points checked against the table and the blocks: links 2-6 (the base and shoulder cannot
# reach either) and the flange.
CHECKED_LINKS = (2, 3, 4, 5, 6)
# Orientation of a downward-pointing end effector (flange towards the table).
DOWN = (0.0, 1.0, 0.0, 0.0)


class KukaKinematics:
    """FK/IK of the arm alone; one instance per thread (a PyBullet client is not thread-safe)."""

    def __init__(self):
        import pybullet as p
        import pybullet_data

        self.p = p
        self.client = p.connect(p.DIRECT)
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        self.robot = p.loadURDF("kuka_iiwa/model.urdf", useFixedBase=True, physicsClientId=self.client)
        info = [p.getJointInfo(self.robot, j, physicsClientId=self.client) for j in range(N_JOINTS)]
        self.lower = np.array([i[8] for i in info])
        self.upper = np.array([i[9] for i in info])

    def _set(self, q: np.ndarray) -> None:
        for j in range(N_JOINTS):
            self.p.resetJointState(self.robot, j, float(q[j]), physicsClientId=self.client)

    def link_positions(self, joints: np.ndarray, links=CHECKED_LINKS) -> np.ndarray:
        """(..., len(links), 3) world positions of ``links`` for (..., 7) joint angles."""
        q = np.asarray(joints, float)
        flat = q.reshape(-1, N_JOINTS)
        out = np.empty((len(flat), len(links), 3))
        for i, qi in enumerate(flat):
            self._set(qi)
            for k, link in enumerate(links):
                out[i, k] = self.p.getLinkState(self.robot, link, computeForwardKinematics=True,
                                                physicsClientId=self.client)[4]
        return out.reshape(*q.shape[:-1], len(links), 3)

    def end_effector_poses(self, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, 3) positions and (K, 4) quaternions (x y z w) of the end effector for (K, 7) joints."""
        q = np.asarray(joints, float).reshape(-1, N_JOINTS)
        pos, orn = np.empty((len(q), 3)), np.empty((len(q), 4))
        for i, qi in enumerate(q):
            self._set(qi)
            pos[i], orn[i] = self.p.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True,
                                                 physicsClientId=self.client)[4:6]
        return pos, orn

    def inverse(self, position, rest: np.ndarray, orientation=DOWN, iterations: int = 60) -> np.ndarray:
        """Joint angles that put the end effector at ``position`` with ``orientation``, near ``rest``."""
        self._set(rest)
        q = self.p.calculateInverseKinematics(
            self.robot, EE_LINK, list(position), list(orientation), lowerLimits=list(self.lower),
            upperLimits=list(self.upper), jointRanges=list(self.upper - self.lower), restPoses=list(rest),
            maxNumIterations=iterations, residualThreshold=1e-5, physicsClientId=self.client)
        return np.clip(np.array(q[:N_JOINTS]), self.lower, self.upper)

    def close(self) -> None:
        if self.client is not None:
            self.p.disconnect(physicsClientId=self.client)
            self.client = None
