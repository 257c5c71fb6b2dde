"""Rotation and rigid-transform primitives, the one home of each (seed 001, eq. A.1-A.4, 6.15).

Functional layer on plain ndarrays: rotations (3, 3), homogeneous matrices (4, 4); ``T_a_b`` is
the pose of frame b in frame a. Angle conventions: URDF roll-pitch-yaw, R = Rz(yaw) Ry(pitch)
Rx(roll); the thesis's XYZ angles of a 3P3R chain, R = Rx(rx) Ry(ry) Rz(rz) (eq. 6.14-6.15).
Compiled twins for numba kernels are in :mod:`roboturb_description.kernels`. No ROS imports.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np


def skew(v: Sequence[float]) -> np.ndarray:
    """Cross-product matrix (3, 3) of a 3-vector: the matrix K with K @ w = v x w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_x(a: float) -> np.ndarray:
    """Rotation (3, 3) by a rad about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation (3, 3) by a rad about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation (3, 3) by a rad about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def axis_angle_matrix(s: Sequence[float], theta: float) -> np.ndarray:
    """Rodrigues' rotation (3, 3) by theta rad about the unit axis s (seed 001, eq. A.2)."""
    K = skew(s)
    return np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * (K @ K)


def joint_motion(axis: Sequence[float], prismatic: bool, q: float) -> np.ndarray:
    """A joint's own motion (4, 4) in its frame: a translation by q m along the unit axis
    (prismatic) or a rotation by q rad about it (revolute, eq. A.2). A link's pose is its
    parent's, then the joint's origin, then this (the URDF's and the /tf tree's composition);
    compiled twin :func:`roboturb_description.kernels.link_frames_into`.
    """
    M = np.eye(4)
    if prismatic:
        M[:3, 3] = np.asarray(axis, dtype=float) * q
    else:
        M[:3, :3] = axis_angle_matrix(axis, q)
    return M


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector (3,) of a rotation matrix, angle in [0, pi) (the log map of SO(3))."""
    c = min(1.0, max(-1.0, (float(np.trace(R)) - 1.0) / 2.0))
    a = math.acos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if a < 1e-9:
        return 0.5 * w
    return a / (2.0 * math.sin(a)) * w


def rotation_error(R: np.ndarray, R_d: np.ndarray) -> np.ndarray:
    """The rotation error e (3,) of R from R_d: R = exp([e]) R_d, e the rotation vector of
    R R_d^T, in the frame of R_d's parent (rad). The one orientation error of the tool's laws
    (the impedance law, the chapter-3 CLIK baselines); compiled twin
    :func:`roboturb_description.kernels.rotation_error_into`.
    """
    return rotation_vector(np.asarray(R, dtype=float) @ np.asarray(R_d, dtype=float).T)


def rodrigues(s: np.ndarray, s0: np.ndarray, theta: float, t: float = 0.0) -> np.ndarray:
    """Rodrigues' homogeneous matrix (4, 4) of a screw displacement (seed 001, eq. A.1-A.4).

    Rotation ``theta`` (rad) about the unit axis ``s`` through ``s0``, then translation ``t`` (m)
    along it. Revolute: t = 0; prismatic: theta = 0; helical: t = pitch * theta.
    """
    R = axis_angle_matrix(s, theta)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = (np.eye(3) - R) @ np.asarray(s0, float) + t * np.asarray(s, float)
    return T


def rodrigues_batch(S: np.ndarray, S0: np.ndarray, theta: np.ndarray, t: np.ndarray
                    ) -> np.ndarray:
    """Vectorized :func:`rodrigues`: S, S0 (n, 3), theta, t (..., n) -> (..., n, 4, 4).

    Leading dimensions of theta and t are configurations (a batch of joint vectors).
    """
    theta, t = np.asarray(theta, float), np.asarray(t, float)
    n = S.shape[0]
    K = np.zeros((n, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -S[:, 2], S[:, 1], -S[:, 0]
    K -= np.transpose(K, (0, 2, 1))
    T = np.zeros(theta.shape + (4, 4))
    R = (np.eye(3) + np.sin(theta)[..., None, None] * K
         + (1.0 - np.cos(theta))[..., None, None] * (K @ K))
    T[..., :3, :3] = R
    T[..., :3, 3] = S0 - np.einsum('...nij,nj->...ni', R, S0) + t[..., None] * S
    T[..., 3, 3] = 1.0
    return T


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """URDF roll-pitch-yaw (3,) -> R = Rz(yaw) Ry(pitch) Rx(roll) (3, 3)."""
    return rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])


def rpy_angles(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of R = Rz(yaw) Ry(pitch) Rx(roll) (yaw = 0 at gimbal lock)."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    if abs(math.cos(pitch)) > 1e-9:
        return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])
    return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0


def rxyz_matrix(rx: float, ry: float, rz: float) -> np.ndarray:
    """R = Rx(rx) Ry(ry) Rz(rz) (seed 001, eq. 6.14-6.15), written out."""
    cx, sx, cy, sy = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    return np.array([[cy * cz, -cy * sz, sy],
                     [cz * sx * sy + cx * sz, cx * cz - sx * sy * sz, -cy * sx],
                     [-cx * cz * sy + sx * sz, cz * sx + cx * sy * sz, cx * cy]])


def rxyz_angles(R: np.ndarray) -> tuple[float, float, float]:
    """Angles (rx, ry, rz) with R = Rx Ry Rz, read off eq. 6.15; |ry| < pi/2 branch.

    The representation is singular at ry = +-pi/2 (cos ry = 0), where rx and rz share an axis.
    """
    ry = math.asin(max(-1.0, min(1.0, R[0, 2])))
    return math.atan2(-R[1, 2], R[2, 2]), ry, math.atan2(-R[0, 1], R[0, 0])


def rxyz_angles_batch(R: np.ndarray) -> np.ndarray:
    """Vectorized :func:`rxyz_angles`: (..., 3, 3) -> (..., 3)."""
    out = np.empty(R.shape[:-2] + (3,))
    out[..., 0] = np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    out[..., 1] = np.arcsin(np.clip(R[..., 0, 2], -1.0, 1.0))
    out[..., 2] = np.arctan2(-R[..., 0, 1], R[..., 0, 0])
    return out


def inv_h(T: np.ndarray) -> np.ndarray:
    """Inverse of a homogeneous matrix (4, 4), or a stack (..., 4, 4)."""
    R = T[..., :3, :3]
    Rt = np.swapaxes(R, -1, -2)
    out = np.zeros(T.shape)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum('...ij,...j->...i', Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def frame(xyz: Sequence[float], rpy: Optional[Sequence[float]] = None) -> np.ndarray:
    """T (4, 4) with origin xyz and URDF orientation rpy (identity when None)."""
    T = np.eye(4)
    T[:3, 3] = xyz
    if rpy is not None:
        T[:3, :3] = rpy_matrix(rpy)
    return T


def pose_from_axes(p: np.ndarray, z_axis: np.ndarray, x_axis: np.ndarray) -> np.ndarray:
    """Torch-tip poses from origin, torch axis and welding direction (ARCHITECTURE.md).

    p, z_axis, x_axis: (3,) or (N, 3). z is the normalized torch axis, x the welding direction
    made orthogonal to z, y = z x x. Returns (4, 4) or (N, 4, 4).
    """
    p, z, x = (np.asarray(a, dtype=float) for a in (p, z_axis, x_axis))
    single = p.ndim == 1
    p, z, x = np.atleast_2d(p), np.atleast_2d(z), np.atleast_2d(x)
    z = z / np.linalg.norm(z, axis=1)[:, None]
    x = x - np.sum(x * z, axis=1)[:, None] * z
    x = x / np.linalg.norm(x, axis=1)[:, None]
    T = np.zeros((len(p), 4, 4))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2], T[:, :3, 3] = x, np.cross(z, x), z, p
    T[:, 3, 3] = 1.0
    return T[0] if single else T
