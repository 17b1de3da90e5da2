"""Pictures of recorded stacking states from PyBullet's TinyRenderer (software: DIRECT mode, no
display, no OpenGL), and the camera's projection of world points into those pictures.

A state is what ``joint_states`` and ``block_poses`` carry: the 7 joint angles and each block's
pose. ``StackingRenderer`` keeps one physics-free scene (table, arm, the four coloured blocks of
the task), puts it in each state and draws it from one fixed camera; ``project`` maps world points
(a planned end-effector path) to pixel coordinates of the same pictures, with the same view and
projection matrices, so an overlay lines up with the rendered arm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rgg_ros.tasks.stacking_spec import N_BLOCKS, N_JOINTS
from sim_bridge.envs.kuka_stacking import KukaStackingEnv

FRAME_WIDTH, FRAME_HEIGHT = 320, 256
# The camera looks at the arm's working circle (blocks at radius 0.6 around the base) from above
# the front-right, far enough that the whole circle and a raised arm stay in the picture.
CAMERA_TARGET = (0.0, 0.0, 0.25)
CAMERA_DISTANCE = 1.9
CAMERA_YAW = 30.0           # degrees
CAMERA_PITCH = -40.0        # degrees
FIELD_OF_VIEW = 50.0        # degrees, vertical
NEAR, FAR = 0.05, 10.0
LIGHT_DIRECTION = (1.0, 1.0, 2.0)
FLOOR_COLOR = (0.86, 0.86, 0.84, 1.0)   # a plain floor: planned paths stand out against it


@dataclass(frozen=True)
class Camera:
    view: np.ndarray            # (4, 4) world -> camera
    projection: np.ndarray      # (4, 4) camera -> clip space
    width: int
    height: int


def make_camera(p, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT) -> tuple[Camera, list, list]:
    """The fixed camera: matrices as numpy (row-major) and as PyBullet's flat column-major lists."""
    view = p.computeViewMatrixFromYawPitchRoll(CAMERA_TARGET, CAMERA_DISTANCE, CAMERA_YAW, CAMERA_PITCH, 0.0, 2)
    projection = p.computeProjectionMatrixFOV(FIELD_OF_VIEW, width / height, NEAR, FAR)
    as_matrix = lambda m: np.asarray(m, dtype=np.float64).reshape(4, 4).T   # noqa: E731 - column-major to numpy
    return Camera(as_matrix(view), as_matrix(projection), width, height), list(view), list(projection)


def project(points: np.ndarray, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) pixel coordinates (x right, y down) of (N, 3) world points, and (N,) whether each lies
    in front of the camera."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    homogeneous = np.concatenate([pts, np.ones((len(pts), 1))], axis=1)
    clip = homogeneous @ (camera.projection @ camera.view).T
    w = clip[:, 3]
    in_front = w > 1e-9
    ndc = clip[:, :3] / np.where(in_front, w, 1.0)[:, None]
    x = (ndc[:, 0] + 1.0) / 2.0 * camera.width
    y = (1.0 - ndc[:, 1]) / 2.0 * camera.height
    return np.stack([x, y], axis=1), in_front


class StackingRenderer:
    """The task's scene, drawn in given states; ``close`` when done."""

    def __init__(self, width: int = FRAME_WIDTH, height: int = FRAME_HEIGHT):
        self.scene = KukaStackingEnv()
        self.p = self.scene.p
        self.camera, self._view, self._projection = make_camera(self.p, width, height)
        self.p.changeVisualShape(self.scene.plane, -1, rgbaColor=list(FLOOR_COLOR), textureUniqueId=-1,
                                 physicsClientId=self.scene.client)

    def render(self, joints: np.ndarray, block_positions: np.ndarray, block_quaternions: np.ndarray) -> np.ndarray:
        """(height, width, 3) uint8 picture of the arm at ``joints`` (7,) and the blocks at their
        (4, 3) positions and (4, 4) quaternions (x y z w)."""
        p, c, env = self.p, self.scene.client, self.scene
        for j in range(N_JOINTS):
            p.resetJointState(env.robot, j, float(joints[j]), physicsClientId=c)
        for b in range(N_BLOCKS):
            p.resetBasePositionAndOrientation(env.blocks[b], [float(v) for v in block_positions[b]],
                                              [float(v) for v in block_quaternions[b]], physicsClientId=c)
        cam = self.camera
        _, _, rgba, _, _ = p.getCameraImage(cam.width, cam.height, self._view, self._projection,
                                            lightDirection=list(LIGHT_DIRECTION), shadow=1,
                                            renderer=p.ER_TINY_RENDERER, physicsClientId=c)
        return np.asarray(rgba, dtype=np.uint8).reshape(cam.height, cam.width, 4)[:, :, :3].copy()

    def close(self) -> None:
        self.scene.close()
