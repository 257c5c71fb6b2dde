"""Compiled (numba) twins of :mod:`roboturb_description.transforms`, of the forward kinematics of
:mod:`roboturb_description.tf_tree` and of the encoder model, for the kernels of the IK and the
driver: one home for each formula. No ROS imports.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .jit import kernel
from .scene import PLANE


@kernel
def spd_solve(A, B):
    """X (n, k) with A X = B, A (n, n) symmetric positive definite (a mass matrix, or J D^-1
    J^T), B (n, k), by Cholesky A = L L^T (only A's lower triangle is read). Raises numpy's
    LinAlgError, as np.linalg.solve does for a singular matrix, where a pivot is not positive
    and finite (A not positive definite). Compiled here rather than LAPACK's solve: numba's
    wrapper of it compiles numpy's shape-error messages and their string code in every process
    that uses it. A function of its own (not inlined): its loops, inlined at each of the contact
    laws' calls, doubled the contact loop's compilation.
    """
    n, k = B.shape[0], B.shape[1]
    L = np.zeros((n, n))
    for j in range(n):
        s = A[j, j]
        for m in range(j):
            s -= L[j, m] * L[j, m]
        if not (s > 0.0 and math.isfinite(s)):
            raise np.linalg.LinAlgError('Matrix is not positive definite.')
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for m in range(j):
                s -= L[i, m] * L[j, m]
            L[i, j] = s / d
    X = np.empty((n, k))
    for c in range(k):
        for i in range(n):                    # L y = b
            s = B[i, c]
            for m in range(i):
                s -= L[i, m] * X[m, c]
            X[i, c] = s / L[i, i]
        for i in range(n - 1, -1, -1):        # L^T x = y
            s = X[i, c]
            for m in range(i + 1, n):
                s -= L[m, i] * X[m, c]
            X[i, c] = s / L[i, i]
    return X


@njit(cache=True, inline='always')
def axis_rotation(a, q, E):
    """Write Rodrigues' rotation by q rad about the unit axis a (3,) into E[:3, :3] (eq. A.2)."""
    axis_rotation_xyz(a[0], a[1], a[2], q, E)


@njit(cache=True, inline='always')
def axis_rotation_xyz(x, y, z, q, E):
    """:func:`axis_rotation` about the axis (x, y, z) given as numbers (no array view)."""
    c, s = math.cos(q), math.sin(q)
    v = 1.0 - c
    E[0, 0] = c + x * x * v
    E[0, 1] = x * y * v - z * s
    E[0, 2] = x * z * v + y * s
    E[1, 0] = y * x * v + z * s
    E[1, 1] = c + y * y * v
    E[1, 2] = y * z * v - x * s
    E[2, 0] = z * x * v - y * s
    E[2, 1] = z * y * v + x * s
    E[2, 2] = c + z * z * v


@njit(cache=True, inline='always')
def rxyz_angles_into(R, out, off):
    """Write (rx, ry, rz) of R = Rx Ry Rz (eq. 6.15) into out[off:off + 3]."""
    out[off + 0] = math.atan2(-R[1, 2], R[2, 2])
    out[off + 1] = math.asin(max(-1.0, min(1.0, R[0, 2])))
    out[off + 2] = math.atan2(-R[0, 1], R[0, 0])


@njit(cache=True, inline='always')
def rotation_error_into(R, R_d, out, off):
    """Write the rotation error of R from R_d, the rotation vector of R R_d^T (3 rad), into
    out[off:off + 3] (:func:`roboturb_description.transforms.rotation_error`).
    """
    E = R @ R_d.T
    c = min(1.0, max(-1.0, (E[0, 0] + E[1, 1] + E[2, 2] - 1.0) / 2.0))
    a = math.acos(c)
    k = 0.5 if a < 1e-9 else a / (2.0 * math.sin(a))
    out[off + 0] = k * (E[2, 1] - E[1, 2])
    out[off + 1] = k * (E[0, 2] - E[2, 0])
    out[off + 2] = k * (E[1, 0] - E[0, 1])


@njit(cache=True, inline='always')
def quantize(x, counts):
    """An encoder's reading of x: the nearest count (counts per unit > 0), or x (counts <= 0)."""
    if counts > 0:
        return math.floor(x * counts + 0.5) / counts
    return x


@njit(cache=True, inline='always')
def rxyz_matrix_into(rx, ry, rz, L):
    """Write R = Rx(rx) Ry(ry) Rz(rz) (eq. 6.14-6.15) into L[:3, :3]."""
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    L[0, 0] = cy * cz
    L[0, 1] = -cy * sz
    L[0, 2] = sy
    L[1, 0] = cz * sx * sy + cx * sz
    L[1, 1] = cx * cz - sx * sy * sz
    L[1, 2] = -cy * sx
    L[2, 0] = -cx * cz * sy + sx * sz
    L[2, 1] = cz * sx + cx * sy * sz
    L[2, 2] = cx * cy



@njit(cache=True, inline='always')
def wall_distance(kind, u, offset, c, x, n):
    """Signed distance (m) of point x (3,) to a wall, positive on its free side; into n (3,)
    the unit normal at the wall's closest point, towards the free side. A plane: unit normal
    u, offset = u . (a point of it). A band (the arm inside a cylinder): unit axis u through c,
    radius offset; distance R - rho, n towards the axis (scene.Cylinder.distance).
    """
    if kind == PLANE:
        for r in range(3):
            n[r] = u[r]
        return u[0] * x[0] + u[1] * x[1] + u[2] * x[2] - offset
    s = (x[0] - c[0]) * u[0] + (x[1] - c[1]) * u[1] + (x[2] - c[2]) * u[2]
    for r in range(3):
        n[r] = c[r] + s * u[r] - x[r]
    rho = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
    if rho > 1e-12:
        for r in range(3):
            n[r] /= rho
    else:                                   # on the axis: every radial direction is nearest
        if abs(u[0]) < 0.9:
            n[0], n[1], n[2] = 0.0, -u[2], u[1]
        else:
            n[0], n[1], n[2] = u[2], 0.0, -u[0]
        m = math.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
        for r in range(3):
            n[r] /= m
    return offset - rho


@kernel
def link_frames_into(oR, op, ax, prism, q, R, p):
    """Forward kinematics of a serial chain, the compiled twin of
    :func:`roboturb_description.tf_tree.link_poses`: each joint frame's rotation R (n, 3, 3) and
    origin p (n, 3) in the base frame at q (n,), written in place. Joint k's origin (oR[k],
    op[k]) in its parent's frame, then its motion along or about the unit axis ax[k]
    (prism[k] = 1: prismatic).
    """
    n = q.shape[0]
    E = np.empty((3, 3))
    Ro = np.empty((3, 3))
    tmp = np.empty(3)
    for k in range(n):
        # Ro = Rprev oR[k], po = pprev + Rprev op[k]
        for i in range(3):
            for j in range(3):
                if k == 0:
                    Ro[i, j] = oR[k, i, j]
                else:
                    Ro[i, j] = (R[k - 1, i, 0] * oR[k, 0, j] + R[k - 1, i, 1] * oR[k, 1, j]
                                + R[k - 1, i, 2] * oR[k, 2, j])
        for i in range(3):
            if k == 0:
                p[k, i] = op[k, i]
            else:
                p[k, i] = p[k - 1, i] + (R[k - 1, i, 0] * op[k, 0] + R[k - 1, i, 1] * op[k, 1]
                                         + R[k - 1, i, 2] * op[k, 2])
        a = ax[k]
        if prism[k] == 1:
            for i in range(3):
                for j in range(3):
                    R[k, i, j] = Ro[i, j]
            for i in range(3):
                tmp[i] = a[i] * q[k]
            for i in range(3):
                p[k, i] += Ro[i, 0] * tmp[0] + Ro[i, 1] * tmp[1] + Ro[i, 2] * tmp[2]
        else:
            axis_rotation(a, q[k], E)
            for i in range(3):
                for j in range(3):
                    R[k, i, j] = Ro[i, 0] * E[0, j] + Ro[i, 1] * E[1, j] + Ro[i, 2] * E[2, j]


@kernel
def point_jacobian_into(oR, op, ax, prism, q, point, R, p, J):
    """The geometric Jacobian of a point fixed in the last link, the one tool Jacobian: J (6, n)
    written with rows (v; omega), the point's linear velocity then the angular velocity, both
    in the base frame (seed 002, eq. 12); R, p the link frames (:func:`link_frames_into`,
    written). The chain as :func:`link_frames_into` takes it; point (3,) in the last link.
    Returns the point in the base frame (3,).
    """
    n = q.shape[0]
    link_frames_into(oR, op, ax, prism, q, R, p)
    tip = p[n - 1] + R[n - 1] @ point
    for k in range(n):
        w = R[k] @ ax[k]
        if prism[k] == 1:
            for i in range(3):
                J[i, k] = w[i]
                J[3 + i, k] = 0.0
        else:
            r = tip - p[k]
            J[0, k] = w[1] * r[2] - w[2] * r[1]
            J[1, k] = w[2] * r[0] - w[0] * r[2]
            J[2, k] = w[0] * r[1] - w[1] * r[0]
            for i in range(3):
                J[3 + i, k] = w[i]
    return tip
