"""Poses and rotations in numpy, in PyBullet's conventions.

Quaternions are ``(x, y, z, w)`` (PyBullet's order, named ``XYZW`` here so that nobody mixes
it up with ``(w, x, y, z)``); positions are metres in the world frame; a :class:`Pose` is a
position and a quaternion. Homogeneous 4x4 matrices are what the batched kinematics uses.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

XYZW = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]


class Pose(NamedTuple):
    position: Vec3
    orientation: XYZW = (0.0, 0.0, 0.0, 1.0)

    def matrix(self) -> np.ndarray:
        return pose_matrix(self.position, self.orientation)

    def rounded(self, digits: int = 4) -> Pose:
        return Pose(tuple(round(float(v), digits) for v in self.position),  # type: ignore[arg-type]
                    tuple(round(float(v), digits) for v in self.orientation))  # type: ignore[arg-type]


def quat_matrix(q: XYZW | np.ndarray) -> np.ndarray:
    """The rotation matrix of a unit quaternion ``(x, y, z, w)``."""
    x, y, z, w = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def matrix_quat(r: np.ndarray) -> XYZW:
    """The unit quaternion ``(x, y, z, w)`` of a rotation matrix (w >= 0)."""
    trace = r[0, 0] + r[1, 1] + r[2, 2]
    if trace > 0:
        s = 2.0 * np.sqrt(trace + 1.0)
        w, x = 0.25 * s, (r[2, 1] - r[1, 2]) / s
        y, z = (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        w, x = (r[2, 1] - r[1, 2]) / s, 0.25 * s
        y, z = (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        w, x = (r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s
        y, z = 0.25 * s, (r[1, 2] + r[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        w, x = (r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s
        y, z = (r[1, 2] + r[2, 1]) / s, 0.25 * s
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    if q[3] < 0:
        q = -q
    return tuple(float(v) for v in q)  # type: ignore[return-value]


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def pose_matrix(position, orientation=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = quat_matrix(orientation)
    m[:3, 3] = position
    return m


def matrix_pose(m: np.ndarray) -> Pose:
    return Pose(tuple(float(v) for v in m[:3, 3]), matrix_quat(m[:3, :3]))  # type: ignore[arg-type]


def multiply(a: Pose, b: Pose) -> Pose:
    """The pose ``b`` expressed in frame ``a``, in the world: ``a * b``."""
    return matrix_pose(a.matrix() @ b.matrix())


def invert(a: Pose) -> Pose:
    return matrix_pose(np.linalg.inv(a.matrix()))


def rotation_error(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """Batched axis-angle vector ``log(target @ current.T)`` for (..., 3, 3) rotations: the
    rotation that takes ``current`` to ``target``, in the world frame."""
    delta = target @ np.swapaxes(current, -1, -2)
    trace = np.clip((np.trace(delta, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(trace)
    axis = np.stack([delta[..., 2, 1] - delta[..., 1, 2], delta[..., 0, 2] - delta[..., 2, 0],
                     delta[..., 1, 0] - delta[..., 0, 1]], axis=-1)
    sin = np.sin(angle)
    scale = np.where(sin > 1e-6, angle / (2.0 * np.maximum(sin, 1e-12)), 0.5)
    return axis * scale[..., None]
