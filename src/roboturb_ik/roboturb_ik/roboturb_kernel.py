"""The Roboturb's two-circuit network, evaluated and integrated in compiled code (numba).

Same mathematics as :class:`roboturb_ik.network.KinematicNetwork` for the network the solver
builds (a serial robot, a 3P3R trajectory chain from the base to the tool frame, a 3P3R chain
from a fixed base frame to a frame on one robot body), with the same joint order
``[robot (n), traj px..rz (6), chain px..rz (6)]`` and the same N, q_e, N_e (eq. 4.22, 6.19,
7.1); the tests check both agree. The loop of Algorithm 2 (eq. 6.16, then 6.17 until closed) runs
here without Python overhead: one LAPACK solve per iteration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from roboturb_description.kernels import axis_rotation, rxyz_angles_into, rxyz_matrix_into

OK, CAP, SINGULAR, NONFINITE = 0, 1, 2, 3
STATUS_TEXT = {OK: 'ok', CAP: 'iteration cap reached', SINGULAR: 'N_s is singular',
               NONFINITE: 'closure error is not finite (diverged)'}


@njit(cache=True)
def _mul44(A, B, out):
    for i in range(4):
        for j in range(4):
            s = 0.0
            for k in range(4):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@njit(cache=True)
def _inv_mul44(A, B, out):
    """Out = A^-1 B for homogeneous A."""
    for i in range(3):
        for j in range(4):
            s = 0.0
            for k in range(3):
                s += A[k, i] * B[k, j]
            out[i, j] = s
        out[i, 3] -= A[0, i] * A[0, 3] + A[1, i] * A[1, 3] + A[2, i] * A[2, 3]
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True)
def _joint_local(Ro, o, ax, kind, pitch, q, out):
    """T_parent_child = origin * exp(axis q) for one joint (kind 0 R, 1 P, 2 H)."""
    E = np.eye(4)
    if kind == 1:
        E[0, 3] = ax[0] * q
        E[1, 3] = ax[1] * q
        E[2, 3] = ax[2] * q
    else:
        axis_rotation(ax, q, E)
        if kind == 2:
            E[0, 3] = ax[0] * pitch * q
            E[1, 3] = ax[1] * pitch * q
            E[2, 3] = ax[2] * pitch * q
    O = np.eye(4)
    O[:3, :3] = Ro
    O[:3, 3] = o
    _mul44(O, E, out)


@njit(cache=True)
def _chain_frame(T_base, v, out):
    """End frame of a 3P3R chain: T_base Trans(v[0:3]) Rx(v[3]) Ry(v[4]) Rz(v[5])."""
    L = np.eye(4)
    rxyz_matrix_into(v[3], v[4], v[5], L)
    L[0, 3] = v[0]
    L[1, 3] = v[1]
    L[2, 3] = v[2]
    _mul44(T_base, L, out)


@njit(cache=True)
def _screws_3p3r(T, rx, ry, p, out, col, sign, row0, prism_first):
    """Write sign * Ad(T) * (3P3R screws at (rx, ry, p)) into out[row0:row0+6, col:col+6].

    prism_first: columns px, py, pz, rx, ry, rz (a virtual chain) or rx, ry, rz, px, py, pz (an
    error chain, in the order of q_e).
    """
    cx, sx, cy, sy = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry)
    W = np.empty((3, 3))
    W[0, 0], W[1, 0], W[2, 0] = 1.0, 0.0, 0.0
    W[0, 1], W[1, 1], W[2, 1] = 0.0, cx, sx
    W[0, 2], W[1, 2], W[2, 2] = sy, -sx * cy, cx * cy
    R = T[:3, :3]
    t = T[:3, 3]
    for k in range(3):
        # rotation k about w_k through p (local), then to the base: w = R w_k, v = (Rp + t) x w
        w0 = R[0, 0] * W[0, k] + R[0, 1] * W[1, k] + R[0, 2] * W[2, k]
        w1 = R[1, 0] * W[0, k] + R[1, 1] * W[1, k] + R[1, 2] * W[2, k]
        w2 = R[2, 0] * W[0, k] + R[2, 1] * W[1, k] + R[2, 2] * W[2, k]
        P0 = R[0, 0] * p[0] + R[0, 1] * p[1] + R[0, 2] * p[2] + t[0]
        P1 = R[1, 0] * p[0] + R[1, 1] * p[1] + R[1, 2] * p[2] + t[1]
        P2 = R[2, 0] * p[0] + R[2, 1] * p[1] + R[2, 2] * p[2] + t[2]
        c = col + (3 + k if prism_first else k)
        out[row0 + 0, c] = sign * w0
        out[row0 + 1, c] = sign * w1
        out[row0 + 2, c] = sign * w2
        out[row0 + 3, c] = sign * (P1 * w2 - P2 * w1)
        out[row0 + 4, c] = sign * (P2 * w0 - P0 * w2)
        out[row0 + 5, c] = sign * (P0 * w1 - P1 * w0)
        # prismatic k along the base frame's axis k (local), rotated to the base
        c = col + (k if prism_first else 3 + k)
        out[row0 + 0, c] = 0.0
        out[row0 + 1, c] = 0.0
        out[row0 + 2, c] = 0.0
        out[row0 + 3, c] = sign * R[0, k]
        out[row0 + 4, c] = sign * R[1, k]
        out[row0 + 5, c] = sign * R[2, k]


@njit(cache=True)
def _error_vector(E, qe, off):
    rxyz_angles_into(E, qe, off)
    qe[off + 3] = E[0, 3]
    qe[off + 4] = E[1, 3]
    qe[off + 5] = E[2, 3]


@njit(cache=True)
def evaluate(q, Ro, o, ax, kind, pitch, T_tool, T_tb, T_cb, end2, T_c2, N, qe, Ne, B):
    """Fill N (12, n+12), q_e (12,), N_e (12, 12) and body poses B (n+1, 4, 4) at q."""
    n = kind.shape[0]
    B[0] = np.eye(4)
    L = np.empty((4, 4))
    for j in range(n):
        _joint_local(Ro[j], o[j], ax[j], kind[j], pitch[j], q[j], L)
        _mul44(B[j], L, B[j + 1])
    N[:, :] = 0.0
    for j in range(n):
        T = B[j + 1]
        w0 = T[0, 0] * ax[j, 0] + T[0, 1] * ax[j, 1] + T[0, 2] * ax[j, 2]
        w1 = T[1, 0] * ax[j, 0] + T[1, 1] * ax[j, 1] + T[1, 2] * ax[j, 2]
        w2 = T[2, 0] * ax[j, 0] + T[2, 1] * ax[j, 1] + T[2, 2] * ax[j, 2]
        if kind[j] == 1:
            xi = (0.0, 0.0, 0.0, w0, w1, w2)
        else:
            h = pitch[j] if kind[j] == 2 else 0.0
            p0, p1, p2 = T[0, 3], T[1, 3], T[2, 3]
            xi = (w0, w1, w2, p1 * w2 - p2 * w1 + h * w0, p2 * w0 - p0 * w2 + h * w1,
                  p0 * w1 - p1 * w0 + h * w2)
        for r in range(6):
            N[r, j] = xi[r]
            if j < end2:
                N[6 + r, j] = xi[r]
    v = q[n:n + 6]
    w = q[n + 6:n + 12]
    _screws_3p3r(T_tb, v[3], v[4], v[0:3], N, n, -1.0, 0, True)
    _screws_3p3r(T_cb, w[3], w[4], w[0:3], N, n + 6, -1.0, 6, True)
    C = np.empty((4, 4))
    F = np.empty((4, 4))
    E = np.empty((4, 4))
    Ne[:, :] = 0.0
    # Circuit 1: the tool frame through the robot, seen from the trajectory chain's end.
    _chain_frame(T_tb, v, C)
    _mul44(B[n], T_tool, F)
    _inv_mul44(C, F, E)
    _error_vector(E, qe, 0)
    _screws_3p3r(C, qe[0], qe[1], qe[3:6], Ne, 0, 1.0, 0, False)
    # Circuit 2: the chain's end frame on body end2, through the robot, seen from the chain.
    _chain_frame(T_cb, w, C)
    _mul44(B[end2], T_c2, F)
    _inv_mul44(C, F, E)
    _error_vector(E, qe, 6)
    _screws_3p3r(C, qe[6], qe[7], qe[9:12], Ne, 6, 1.0, 6, False)


@njit(cache=True)
def _closure(qe):
    pos = 0.0
    rot = 0.0
    for c in range(2):
        a = math.sqrt(qe[6 * c] ** 2 + qe[6 * c + 1] ** 2 + qe[6 * c + 2] ** 2)
        b = math.sqrt(qe[6 * c + 3] ** 2 + qe[6 * c + 4] ** 2 + qe[6 * c + 5] ** 2)
        rot = max(rot, a)
        pos = max(pos, b)
    return pos, rot


@njit(cache=True)
def integrate(q, dq_p, prim, sec, Ro, o, ax, kind, pitch, T_tool, T_tb, T_cb, end2, T_c2,
              ke_dt, tol, max_iter, Ns_out, B):
    """Algorithm 2 for one primary displacement, in place on q.

    Eq. 6.16 from the current state, then eq. 6.17 until max closure error <= tol. Returns
    (status, iterations, closure position error m, closure orientation error rad); on return N_s
    of the final state is in Ns_out and the body poses in B.
    """
    m = q.shape[0]
    N = np.empty((12, m))
    qe = np.empty(12)
    Ne = np.empty((12, 12))
    evaluate(q, Ro, o, ax, kind, pitch, T_tool, T_tb, T_cb, end2, T_c2, N, qe, Ne, B)
    it = 0
    while True:
        rhs = Ne @ (ke_dt * qe)
        if it == 0:
            for r in range(12):
                s = 0.0
                for k in range(prim.shape[0]):
                    s += N[r, prim[k]] * dq_p[k]
                rhs[r] += s
        for r in range(12):
            for k in range(12):
                Ns_out[r, k] = N[r, sec[k]]
        try:
            dq_s = np.linalg.solve(Ns_out, rhs)
        except Exception:  # noqa: BLE001 - numba raises a generic LinAlgError
            return SINGULAR, it, np.inf, np.inf
        if it == 0:
            for k in range(prim.shape[0]):
                q[prim[k]] += dq_p[k]
        for k in range(12):
            q[sec[k]] -= dq_s[k]
        it += 1
        evaluate(q, Ro, o, ax, kind, pitch, T_tool, T_tb, T_cb, end2, T_c2, N, qe, Ne, B)
        pos, rot = _closure(qe)
        if not (math.isfinite(pos) and math.isfinite(rot)):
            return NONFINITE, it, pos, rot
        if max(pos, rot) <= tol:
            for r in range(12):
                for k in range(12):
                    Ns_out[r, k] = N[r, sec[k]]
            return OK, it, pos, rot
        if it >= max_iter:
            return CAP, it, pos, rot


@njit(cache=True)
def point_wall_distances(B, body, xyz, normals, offsets, out):
    """Signed distances of the monitored points to the walls into ``out`` (P, W).

    Points: body indices (P,) and offsets in their bodies (P, 3); walls: normals (W, 3) and
    n . point (W,); body poses B (bodies, 4, 4).
    """
    for p in range(body.shape[0]):
        T = B[body[p]]
        x = T[0, 0] * xyz[p, 0] + T[0, 1] * xyz[p, 1] + T[0, 2] * xyz[p, 2] + T[0, 3]
        y = T[1, 0] * xyz[p, 0] + T[1, 1] * xyz[p, 1] + T[1, 2] * xyz[p, 2] + T[1, 3]
        z = T[2, 0] * xyz[p, 0] + T[2, 1] * xyz[p, 1] + T[2, 2] * xyz[p, 2] + T[2, 3]
        for w in range(normals.shape[0]):
            out[p, w] = normals[w, 0] * x + normals[w, 1] * y + normals[w, 2] * z - offsets[w]
