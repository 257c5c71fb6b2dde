"""Rigid-body dynamics by spatial algebra in ground coordinates (Featherstone, "Rigid Body
Dynamics Algorithms", 2008, ch. 6-7): the composite-rigid-body algorithm (CRBA) for the mass
matrix and the articulated-body algorithm (ABA) for forward dynamics in O(n), compiled, beside
the Lagrange-Euler and Newton-Euler references of :mod:`roboturb_sim.dynamics` (tested equal).

Every spatial quantity is in the base frame, about the base origin O: motions (omega; v_O),
forces (n_O; f). A link's spatial inertia about O is [[I_c - m [c]^2, m [c]], [-m [c], m 1]]
(c its centre of mass, I_c its rotational inertia about c, both in the base frame); a joint's
screw is (w; p x w) (revolute through p) or (0; w) (prismatic). Gravity enters as the base's
acceleration (0; -g).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import link_frames_into


@inner
def _links(arm, q, S, I):
    """Joint screws S (n, 6) and link spatial inertias I (n, 6, 6) of ``arm`` (structs.Arm) at q
    (loops: no small-matrix calls, no allocation per link).
    """
    oR, op, ax, prism = arm.oR, arm.op, arm.ax, arm.prism
    mass, com, inertia = arm.mass, arm.com, arm.inertia
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    link_frames_into(oR, op, ax, prism, q, R, p)
    w = np.empty(3)
    c = np.empty(3)
    RI = np.empty((3, 3))
    Ic = np.empty((3, 3))
    for k in range(n):
        for i in range(3):
            w[i] = R[k, i, 0] * ax[k, 0] + R[k, i, 1] * ax[k, 1] + R[k, i, 2] * ax[k, 2]
            c[i] = p[k, i] + R[k, i, 0] * com[k, 0] + R[k, i, 1] * com[k, 1] \
                + R[k, i, 2] * com[k, 2]
        if prism[k] == 1:
            for i in range(3):
                S[k, i] = 0.0
                S[k, 3 + i] = w[i]
        else:
            for i in range(3):
                S[k, i] = w[i]
            S[k, 3] = p[k, 1] * w[2] - p[k, 2] * w[1]
            S[k, 4] = p[k, 2] * w[0] - p[k, 0] * w[2]
            S[k, 5] = p[k, 0] * w[1] - p[k, 1] * w[0]
        for i in range(3):
            for j in range(3):
                RI[i, j] = R[k, i, 0] * inertia[k, 0, j] + R[k, i, 1] * inertia[k, 1, j] \
                    + R[k, i, 2] * inertia[k, 2, j]
        for i in range(3):
            for j in range(3):
                Ic[i, j] = RI[i, 0] * R[k, j, 0] + RI[i, 1] * R[k, j, 1] + RI[i, 2] * R[k, j, 2]
        m = mass[k]
        # I_c - m [c]^2 = I_c + m (|c|^2 1 - c c^T); m [c] and -m [c]; m 1
        cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        for i in range(3):
            for j in range(3):
                I[k, i, j] = Ic[i, j] - m * c[i] * c[j] + (m * cc if i == j else 0.0)
                I[k, 3 + i, 3 + j] = m if i == j else 0.0
        mc0, mc1, mc2 = m * c[0], m * c[1], m * c[2]
        I[k, 0, 3], I[k, 0, 4], I[k, 0, 5] = 0.0, -mc2, mc1
        I[k, 1, 3], I[k, 1, 4], I[k, 1, 5] = mc2, 0.0, -mc0
        I[k, 2, 3], I[k, 2, 4], I[k, 2, 5] = -mc1, mc0, 0.0
        for i in range(3):
            for j in range(3):
                I[k, 3 + i, j] = I[k, j, 3 + i]


@njit(cache=True, inline='always')
def _mat6_vec(M, v, out):
    for i in range(6):
        out[i] = (M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2] + M[i, 3] * v[3]
                  + M[i, 4] * v[4] + M[i, 5] * v[5])


@njit(cache=True, inline='always')
def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@njit(cache=True, inline='always')
def _cross_motion(V, m, out):
    """Spatial motion cross product: out = V x m."""
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    out[0] = w1 * m[2] - w2 * m[1]
    out[1] = w2 * m[0] - w0 * m[2]
    out[2] = w0 * m[1] - w1 * m[0]
    out[3] = w1 * m[5] - w2 * m[4] + v1 * m[2] - v2 * m[1]
    out[4] = w2 * m[3] - w0 * m[5] + v2 * m[0] - v0 * m[2]
    out[5] = w0 * m[4] - w1 * m[3] + v0 * m[1] - v1 * m[0]


@njit(cache=True, inline='always')
def _cross_force(V, f, out):
    """Spatial force cross product: out = V x* f."""
    w0, w1, w2, v0, v1, v2 = V[0], V[1], V[2], V[3], V[4], V[5]
    out[0] = w1 * f[2] - w2 * f[1] + v1 * f[5] - v2 * f[4]
    out[1] = w2 * f[0] - w0 * f[2] + v2 * f[3] - v0 * f[5]
    out[2] = w0 * f[1] - w1 * f[0] + v0 * f[4] - v1 * f[3]
    out[3] = w1 * f[5] - w2 * f[4]
    out[4] = w2 * f[3] - w0 * f[5]
    out[5] = w0 * f[4] - w1 * f[3]


@kernel
def crba(arm, q):
    """Mass matrix H (n, n): H_ij = S_i^T Ic_max(i,j) S_j, Ic_k the composite inertia of links
    k..n-1 (RBDA eq. 6.12, serial chain).
    """
    n = q.shape[0]
    S = np.empty((n, 6))
    I = np.empty((n, 6, 6))
    _links(arm, q, S, I)
    H = np.empty((n, n))
    Ic = np.zeros((6, 6))
    F = np.empty(6)
    for k in range(n - 1, -1, -1):
        for i in range(6):
            for j in range(6):
                Ic[i, j] += I[k, i, j]
        _mat6_vec(Ic, S[k], F)
        for j in range(k + 1):
            H[k, j] = _dot6(S[j], F)
            H[j, k] = H[k, j]
    return H


@kernel
def aba(arm, q, qd, tau):
    """Joint accelerations (n,) of ``arm`` (structs.Arm) by the articulated-body algorithm (RBDA
    Table 7.1) in ground coordinates: O(n), no mass matrix.
    """
    g = arm.g
    n = q.shape[0]
    S = np.empty((n, 6))
    IA = np.empty((n, 6, 6))
    _links(arm, q, S, IA)
    V = np.zeros(6)
    c = np.empty((n, 6))
    pA = np.empty((n, 6))
    tmp = np.empty(6)
    IV = np.empty(6)
    for k in range(n):
        for i in range(6):
            V[i] += S[k, i] * qd[k]
        _cross_motion(V, S[k], tmp)
        for i in range(6):
            c[k, i] = tmp[i] * qd[k]
        _mat6_vec(IA[k], V, IV)
        _cross_force(V, IV, tmp)
        for i in range(6):
            pA[k, i] = tmp[i]
    U = np.empty((n, 6))
    D = np.empty(n)
    u = np.empty(n)
    Ic = np.empty(6)
    for k in range(n - 1, -1, -1):
        _mat6_vec(IA[k], S[k], tmp)
        for i in range(6):
            U[k, i] = tmp[i]
        D[k] = _dot6(S[k], U[k])
        u[k] = tau[k] - _dot6(S[k], pA[k])
        if k > 0:
            # Ia = IA - U U^T / D into IA[k - 1]; pa = pA + Ia c + U u / D into pA[k - 1]
            inv = 1.0 / D[k]
            for i in range(6):
                for j in range(6):
                    IA[k, i, j] -= U[k, i] * U[k, j] * inv
            _mat6_vec(IA[k], c[k], Ic)
            for i in range(6):
                pA[k - 1, i] += pA[k, i] + Ic[i] + U[k, i] * u[k] * inv
                for j in range(6):
                    IA[k - 1, i, j] += IA[k, i, j]
    A = np.zeros(6)
    A[3], A[4], A[5] = -g[0], -g[1], -g[2]
    qdd = np.empty(n)
    for k in range(n):
        for i in range(6):
            A[i] += c[k, i]
        qdd[k] = (u[k] - _dot6(U[k], A)) / D[k]
        for i in range(6):
            A[i] += S[k, i] * qdd[k]
    return qdd
