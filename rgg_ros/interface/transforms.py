"""Rigid transforms as TF carries them: a translation and a unit quaternion (x, y, z, w).

``Transform`` maps coordinates in a child frame to its parent frame (what a
geometry_msgs/TransformStamped from ``header.frame_id`` to ``child_frame_id`` says: the child's
pose in the parent). Composition, inverse, interpolation (linear translation, slerp rotation) and
the planar uses the planner needs: a pose (x, y, yaw) and a velocity (vx, vy). numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Quaternions closer than this to parallel are interpolated linearly (slerp's sine is ~0 there)
SLERP_LINEAR_DOT = 0.9995


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The Hamilton product a * b of (x, y, z, w) quaternions: rotate by b, then by a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse rotation of a unit quaternion."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The 3-vector ``v`` rotated by the unit quaternion ``q``."""
    u, w = q[:3], q[3]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def yaw_quaternion(yaw: float) -> np.ndarray:
    """The rotation by ``yaw`` about z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)])


def slerp(a: np.ndarray, b: np.ndarray, u: float) -> np.ndarray:
    """The rotation ``u`` of the way from ``a`` to ``b`` along the shorter arc (u in [0, 1])."""
    dot = float(np.dot(a, b))
    if dot < 0.0:              # q and -q are the same rotation: take the shorter way round
        b, dot = -b, -dot
    if dot > SLERP_LINEAR_DOT:
        q = a + u * (b - a)
        return q / np.linalg.norm(q)
    theta = math.acos(min(1.0, dot))
    return (math.sin((1.0 - u) * theta) * a + math.sin(u * theta) * b) / math.sin(theta)


@dataclass(frozen=True)
class Transform:
    """Child coordinates -> parent coordinates: ``p_parent = rotation * p_child + translation``."""

    translation: np.ndarray     # (3,)
    rotation: np.ndarray        # (4,) unit quaternion x, y, z, w

    @staticmethod
    def identity() -> Transform:
        return Transform(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))

    @staticmethod
    def planar(x: float, y: float, yaw: float) -> Transform:
        """The transform of a frame at (x, y) turned by ``yaw`` about z."""
        return Transform(np.array([float(x), float(y), 0.0]), yaw_quaternion(yaw))

    @staticmethod
    def of(translation, rotation) -> Transform:
        """From plain sequences; the quaternion normalized (ValueError if it is zero or not finite)."""
        t = np.asarray(translation, dtype=np.float64).reshape(3)
        q = np.asarray(rotation, dtype=np.float64).reshape(4)
        norm = float(np.linalg.norm(q))
        if not (np.isfinite(t).all() and np.isfinite(q).all()):
            raise ValueError(f"transform with NaN or inf: translation {t.tolist()}, rotation {q.tolist()}")
        if norm < 1e-9:
            raise ValueError(f"transform with a zero quaternion {q.tolist()}")
        return Transform(t, q / norm)

    def __mul__(self, other: Transform) -> Transform:
        """``self * other``: first ``other`` (c -> b), then ``self`` (b -> a): c -> a."""
        return Transform(self.translation + rotate(self.rotation, other.translation),
                         quaternion_multiply(self.rotation, other.rotation))

    def inverse(self) -> Transform:
        q = quaternion_conjugate(self.rotation)
        return Transform(-rotate(q, self.translation), q)

    def interpolate(self, other: Transform, u: float) -> Transform:
        """``u`` of the way from self (u = 0) to other (u = 1)."""
        return Transform(self.translation + u * (other.translation - self.translation),
                         slerp(self.rotation, other.rotation, u))

    @property
    def yaw(self) -> float:
        """The rotation's heading about z (planar frames: their whole rotation)."""
        x, y, z, w = self.rotation
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    def apply_point(self, xy) -> np.ndarray:
        """A planar point (x, y, at z 0) of the child frame in the parent frame: (x, y)."""
        p = rotate(self.rotation, np.array([float(xy[0]), float(xy[1]), 0.0])) + self.translation
        return p[:2]

    def apply_vector(self, vxy) -> np.ndarray:
        """A planar vector (a velocity) of the child frame in the parent's axes: rotated, not moved."""
        return rotate(self.rotation, np.array([float(vxy[0]), float(vxy[1]), 0.0]))[:2]

    def apply_pose(self, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """A planar pose of the child frame in the parent frame: (x, y, yaw)."""
        px, py = self.apply_point((x, y))
        return float(px), float(py), (self * Transform.planar(0.0, 0.0, yaw)).yaw
