"""Screws and screw displacements (seed 001, §4.1 and appendix A).

Functional layer on plain ndarrays. A normalized screw (twist axis) is a 6-vector
``xi = (s; s0 x s + h s)`` (eq. 4.3): ``s`` the unit axis, ``s0`` a point on it, ``h`` the pitch;
a prismatic joint is ``(0; s)``. Its magnitude is the joint rate (eq. 4.2), so ``xi * qdot`` is
the twist ``(omega; v_O)`` with ``v_O`` the velocity of the body point passing through the
reference origin. Homogeneous matrices are (4, 4); ``T_a_b`` is the pose of frame b in frame a.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

REVOLUTE, PRISMATIC, HELICAL = 'R', 'P', 'H'
JOINT_TYPES = (REVOLUTE, PRISMATIC, HELICAL)


def skew(v: np.ndarray) -> np.ndarray:
    """(3, 3) cross-product matrix of v (3,)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (np.cross is slow on small arrays)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def unit(v: Sequence[float], what: str = 'axis') -> np.ndarray:
    """v normalized; raises ValueError naming ``what`` when v is (near) zero or not finite."""
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f'{what} must be a finite non-zero 3-vector, got {v.tolist()}')
    return v / n


def joint_screw(kind: str, s: np.ndarray, s0: np.ndarray, pitch: float = 0.0) -> np.ndarray:
    """Normalized screw (6,) of an R, P or H joint with unit axis s through point s0 (eq. 4.3)."""
    s = np.asarray(s, dtype=float)
    if kind == PRISMATIC:
        return np.concatenate([np.zeros(3), s])
    h = pitch if kind == HELICAL else 0.0
    return np.concatenate([s, cross(np.asarray(s0, float), s) + h * s])


def rodrigues(s: np.ndarray, s0: np.ndarray, theta: float, t: float = 0.0) -> np.ndarray:
    """Rodrigues' homogeneous matrix (4, 4) of a screw displacement (seed 001, eq. A.1-A.4).

    Rotation ``theta`` (rad) about the unit axis ``s`` through ``s0``, then translation ``t`` (m)
    along it. Revolute: t = 0; prismatic: theta = 0; helical: t = pitch * theta.
    """
    c, sn = math.cos(theta), math.sin(theta)
    K = skew(s)
    R = np.eye(3) + sn * K + (1.0 - c) * (K @ K)
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = (np.eye(3) - R) @ s0 + t * np.asarray(s)
    return T


def rodrigues_batch(S: np.ndarray, S0: np.ndarray, theta: np.ndarray, t: np.ndarray
                    ) -> np.ndarray:
    """Vectorized :func:`rodrigues`: S, S0 (n, 3), theta, t (n,) -> (n, 4, 4)."""
    n = S.shape[0]
    c, sn = np.cos(theta), np.sin(theta)
    x, y, z = S[:, 0], S[:, 1], S[:, 2]
    v = 1.0 - c
    T = np.zeros((n, 4, 4))
    T[:, 0, 0] = c + x * x * v
    T[:, 0, 1] = x * y * v - z * sn
    T[:, 0, 2] = x * z * v + y * sn
    T[:, 1, 0] = y * x * v + z * sn
    T[:, 1, 1] = c + y * y * v
    T[:, 1, 2] = y * z * v - x * sn
    T[:, 2, 0] = z * x * v - y * sn
    T[:, 2, 1] = z * y * v + x * sn
    T[:, 2, 2] = c + z * z * v
    R = T[:, :3, :3]
    T[:, :3, 3] = S0 - np.einsum('nij,nj->ni', R, S0) + t[:, None] * S
    T[:, 3, 3] = 1.0
    return T


def adjoint(T: np.ndarray) -> np.ndarray:
    """(6, 6) screw coordinate transform for (omega; v) ordering (eq. 4.6): xi_a = Ad(T_a_b) xi_b."""
    R, p = T[:3, :3], T[:3, 3]
    A = np.zeros((6, 6))
    A[:3, :3] = R
    A[3:, 3:] = R
    A[3:, :3] = skew(p) @ R
    return A


def transform_screws(T: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Apply Ad(T) to screws stacked as columns X (6, m); cheaper than forming Ad."""
    R, p = T[:3, :3], T[:3, 3]
    w = R @ X[:3]
    v = R @ X[3:] + cross(p, w.T).T
    return np.vstack([w, v])


def inv_h(T: np.ndarray) -> np.ndarray:
    """Inverse of a homogeneous matrix (4, 4)."""
    R, p = T[:3, :3], T[:3, 3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ p
    return out


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rxyz_matrix(rx: float, ry: float, rz: float) -> np.ndarray:
    """R = Rx(rx) Ry(ry) Rz(rz) (seed 001, eq. 6.14-6.15)."""
    return rot_x(rx) @ rot_y(ry) @ rot_z(rz)


def rxyz_angles(R: np.ndarray) -> tuple[float, float, float]:
    """Angles (rx, ry, rz) with R = Rx Ry Rz, read off eq. 6.15; |ry| < pi/2 branch.

    The representation is singular at ry = +-pi/2 (cos ry = 0), where rx and rz share an axis.
    """
    ry = math.asin(max(-1.0, min(1.0, R[0, 2])))
    rx = math.atan2(-R[1, 2], R[2, 2])
    rz = math.atan2(-R[0, 1], R[0, 0])
    return rx, ry, rz


def screws_3p3r(qe: Sequence[float]) -> np.ndarray:
    """Screws (6, 6) of a 3P3R chain at joint values qe = (rx, ry, rz, px, py, pz), in its base.

    The chain's displacement is Trans(p) Rx Ry Rz (§4.3.4); columns in the order of qe. The
    rotations act about axes through p: rx about x, ry about Rx y, rz about Rx Ry z.
    """
    rx, ry, _ = qe[0], qe[1], qe[2]
    p = np.asarray(qe[3:6], dtype=float)
    cx, sx, cy, sy = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry)
    wx = np.array([1.0, 0.0, 0.0])
    wy = np.array([0.0, cx, sx])
    wz = np.array([sy, -sx * cy, cx * cy])
    X = np.zeros((6, 6))
    W = np.column_stack([wx, wy, wz])
    X[:3, :3] = W
    X[3:, :3] = cross(p, W.T).T
    X[3:, 3:] = np.eye(3)
    return X


def pose_error_vector(E: np.ndarray) -> np.ndarray:
    """Closure error vector q_e = (rx, ry, rz, px, py, pz) of an error matrix E (eq. 6.13-6.15)."""
    rx, ry, rz = rxyz_angles(E[:3, :3])
    return np.array([rx, ry, rz, E[0, 3], E[1, 3], E[2, 3]])


def fk_successive(T_c_r: np.ndarray, screws_r: Sequence[tuple[str, np.ndarray, np.ndarray, float]],
                  q: Sequence[float], T_r_k: np.ndarray) -> np.ndarray:
    """Pose of body k in body c by successive screw displacements (seed 001, eq. A.7).

    ``T_c_r``: pose of the reference frame (on body r) in c at the initial posture; ``screws_r``:
    (kind, s, s0, pitch) of joints c+1..k in the reference frame at the initial posture; ``q``:
    their displacements from the initial posture; ``T_r_k``: pose of the point frame on k in the
    reference frame at the initial posture. Returns ``T_c_k`` (4, 4).
    """
    T = np.array(T_c_r, dtype=float)
    for (kind, s, s0, pitch), qi in zip(screws_r, q):
        if kind == PRISMATIC:
            T = T @ rodrigues(s, s0, 0.0, qi)
        elif kind == HELICAL:
            T = T @ rodrigues(s, s0, qi, pitch * qi)
        else:
            T = T @ rodrigues(s, s0, qi)
    return T @ T_r_k
