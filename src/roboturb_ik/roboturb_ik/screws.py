"""Screws and screw displacements (seed 001, §4.1 and appendix A).

Functional layer on plain ndarrays. A normalized screw (twist axis) is a 6-vector
``xi = (s; s0 x s + h s)`` (eq. 4.3): ``s`` the unit axis, ``s0`` a point on it, ``h`` the pitch;
a prismatic joint is ``(0; s)``. Its magnitude is the joint rate (eq. 4.2), so ``xi * qdot`` is
the twist ``(omega; v_O)`` with ``v_O`` the velocity of the body point passing through the
reference origin. Homogeneous matrices are (4, 4); ``T_a_b`` is the pose of frame b in frame a.
The rotation primitives (Rodrigues, XYZ angles, inverse) live in roboturb_description.transforms.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from roboturb_description.model import HELICAL, PRISMATIC
from roboturb_description.transforms import rxyz_angles, skew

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
    """Apply Ad(T) to screws stacked as columns X (6, m); cheaper than forming Ad."""
    R, p = T[:3, :3], T[:3, 3]
    w = R @ X[:3]
    v = R @ X[3:] + cross(p, w.T).T
    return np.vstack([w, v])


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
