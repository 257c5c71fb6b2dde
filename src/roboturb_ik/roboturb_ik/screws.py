"""Screws and screw displacements (seed 001, §4.1 and appendix A).

Functional layer on plain ndarrays. A normalized screw (twist axis) is a 6-vector
``xi = (s; s0 x s + h s)`` (eq. 4.3): ``s`` the unit axis, ``s0`` a point on it, ``h`` the pitch;
a prismatic joint is ``(0; s)``. Its magnitude is the joint rate (eq. 4.2), so ``xi * qdot`` is
the twist ``(omega; v_O)`` with ``v_O`` the velocity of the body point passing through the
reference origin. Homogeneous matrices are (4, 4); ``T_a_b`` is the pose of frame b in frame a.
The rotation primitives (Rodrigues, XYZ angles, inverse) live in roboturb_description.transforms.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from roboturb_description.model import HELICAL, PRISMATIC
from roboturb_description.transforms import rxyz_angles_batch, skew

__all__ = ['adjoint', 'cross', 'joint_screw', 'pose_error_vector', 'screws_3p3r',
           'transform_screws']


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (..., 3) arrays (np.cross is slow on small arrays)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def joint_screw(kind: str, s: np.ndarray, s0: np.ndarray, pitch: float = 0.0) -> np.ndarray:
    """Normalized screw (6,) of an R, P or H joint with unit axis s through point s0 (eq. 4.3)."""
    s = np.asarray(s, dtype=float)
    if kind == PRISMATIC:
        return np.concatenate([np.zeros(3), s])
    h = pitch if kind == HELICAL else 0.0
    return np.concatenate([s, cross(np.asarray(s0, float), s) + h * s])


def adjoint(T: np.ndarray) -> np.ndarray:
    """(6, 6) screw transform, (omega; v) ordering (eq. 4.6): xi_a = Ad(T_a_b) xi_b."""
    R, p = T[:3, :3], T[:3, 3]
    A = np.zeros((6, 6))
    A[:3, :3] = R
    A[3:, 3:] = R
    A[3:, :3] = skew(p) @ R
    return A


def transform_screws(T: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Apply Ad(T) to screws stacked as columns X (6, m); cheaper than forming Ad. Leading
    dimensions of T (..., 4, 4) and X (..., 6, m) broadcast.
    """
    R, p = T[..., :3, :3], T[..., :3, 3]
    w = R @ X[..., :3, :]
    v = R @ X[..., 3:, :] + np.swapaxes(cross(p[..., None, :], np.swapaxes(w, -1, -2)), -1, -2)
    return np.concatenate([w, v], axis=-2)


def screws_3p3r(qe: Sequence[float]) -> np.ndarray:
    """Screws (6, 6) of a 3P3R chain at joint values qe = (rx, ry, rz, px, py, pz), in its base;
    qe (..., 6) gives (..., 6, 6).

    The chain's displacement is Trans(p) Rx Ry Rz (§4.3.4); columns in the order of qe. The
    rotations act about axes through p: rx about x, ry about Rx y, rz about Rx Ry z.
    """
    qe = np.asarray(qe, dtype=float)
    rx, ry, p = qe[..., 0], qe[..., 1], qe[..., 3:6]
    cx, sx, cy, sy = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry)
    X = np.zeros(qe.shape[:-1] + (6, 6))
    W = X[..., :3, :3]               # columns wx = x, wy = Rx y, wz = Rx Ry z
    W[..., 0, 0] = 1.0
    W[..., 1, 1], W[..., 2, 1] = cx, sx
    W[..., 0, 2], W[..., 1, 2], W[..., 2, 2] = sy, -sx * cy, cx * cy
    X[..., 3:, :3] = np.swapaxes(cross(p[..., None, :], np.swapaxes(W, -1, -2)), -1, -2)
    X[..., 3:, 3:] = np.eye(3)
    return X


def pose_error_vector(E: np.ndarray) -> np.ndarray:
    """Closure error vector q_e = (rx, ry, rz, px, py, pz) of an error matrix E (eq. 6.13-6.15);
    E (..., 4, 4) gives (..., 6).
    """
    return np.concatenate([rxyz_angles_batch(E[..., :3, :3]), E[..., :3, 3]], axis=-1)
