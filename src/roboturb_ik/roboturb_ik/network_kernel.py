"""The Davies network step in compiled code (numba): a robot's network of virtual chains,
evaluated and integrated by Algorithm 2.

Same mathematics as :class:`roboturb_ik.network.KinematicNetwork` for the networks the solver
builds: a serial robot and C circuits, each closed by a 3P3R virtual chain from a fixed base
frame to a frame on one robot body (circuit 1: the trajectory chain on the tool frame; then the
carriage or collision chains), with the joint order ``[robot (n), chain 1 px..rz (6), ...,
chain C px..rz (6)]`` and the same N, q_e, N_e (eq. 4.22, 6.19, 7.1); the tests check both
agree, with two circuits and with three. The loop of Algorithm 2 (eq. 6.16, then 6.17 until
closed) runs here without Python overhead: one Gaussian elimination per iteration.

The robot (:class:`structs.Robot`), a network's circuits and split (:class:`structs.Net`) and
Algorithm 2's scratch (:class:`structs.Scratch`) travel as structrefs (one reference: the
module structs says why); how a point's step is made, a few numbers, as :class:`Step`.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from roboturb_description.bundles import made
from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import axis_rotation_xyz, rxyz_angles_into, rxyz_matrix_into

from .structs import NET_FIELDS, ROBOT_FIELDS, Net, Robot, Scratch

F8, I8 = np.float64, np.int64

OK, CAP, SINGULAR, NONFINITE = 0, 1, 2, 3
STATUS_TEXT = {OK: 'ok', CAP: 'iteration cap reached', SINGULAR: 'N_s is singular',
               NONFINITE: 'closure error is not finite (diverged)'}

# How a point's step is made: Algorithm 2's gain K_e dt, tolerance and iteration cap (eq.
# 6.16-6.17); the carriage's rate along long_dir (3,) with the rail's return gain and offset
# (eq. 7.1).
Step = namedtuple('Step', 'ke_dt tol max_iter long_dir rail_return rail_offset')
# The helpers index whole arrays (B[j, r, c], q[off + k]) rather than taking views (B[j],
# q[7:13]): every view numba makes takes and drops a reference to its parent's buffer (atomic
# operations), which cost more than the arithmetic here (2.6 -> 0.6 us an evaluation).

# Homogeneous products skip the bottom row [0 0 0 1]: its terms add an exact 0 (or the
# translation times 1), so the sums below, in the same order, are the full products' (to the
# bit, but for the sign of an exact zero).

@njit(cache=True, inline='always')
def _body_mul44(B, j, A, out):
    """Out = B[j] A for the body poses B (bodies, 4, 4), homogeneous A."""
    for r in range(3):
        for c in range(3):
            out[r, c] = B[j, r, 0] * A[0, c] + B[j, r, 1] * A[1, c] + B[j, r, 2] * A[2, c]
        out[r, 3] = (B[j, r, 0] * A[0, 3] + B[j, r, 1] * A[1, 3] + B[j, r, 2] * A[2, 3]
                     + B[j, r, 3])
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, inline='always')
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


@inner
def _forward(q, robot, B, E, L):
    """Body poses B[j + 1] = B[j] origin_j exp(axis_j q_j) (kind 0 R, 1 P, 2 H); E, L: scratch."""
    Ro, o, ax, kind, pitch = robot.Ro, robot.o, robot.ax, robot.kind, robot.pitch
    for r in range(4):
        for c in range(4):
            B[0, r, c] = 1.0 if r == c else 0.0
    for j in range(kind.shape[0]):
        qj = q[j]
        a0, a1, a2 = ax[j, 0], ax[j, 1], ax[j, 2]
        if kind[j] == 1:
            for r in range(3):
                for c in range(3):
                    E[r, c] = 1.0 if r == c else 0.0
            d0, d1, d2 = a0 * qj, a1 * qj, a2 * qj
        else:
            axis_rotation_xyz(a0, a1, a2, qj, E)
            h = pitch[j] * qj if kind[j] == 2 else 0.0
            d0, d1, d2 = a0 * h, a1 * h, a2 * h
        # L = origin * [E d; 0 1], then B[j + 1] = B[j] L
        for r in range(3):
            for c in range(3):
                L[r, c] = Ro[j, r, 0] * E[0, c] + Ro[j, r, 1] * E[1, c] + Ro[j, r, 2] * E[2, c]
            L[r, 3] = Ro[j, r, 0] * d0 + Ro[j, r, 1] * d1 + Ro[j, r, 2] * d2 + o[j, r]
        for r in range(3):
            for c in range(3):
                B[j + 1, r, c] = B[j, r, 0] * L[0, c] + B[j, r, 1] * L[1, c] + B[j, r, 2] * L[2, c]
            B[j + 1, r, 3] = (B[j, r, 0] * L[0, 3] + B[j, r, 1] * L[1, 3] + B[j, r, 2] * L[2, 3]
                              + B[j, r, 3])
        B[j + 1, 3, 0], B[j + 1, 3, 1], B[j + 1, 3, 2], B[j + 1, 3, 3] = 0.0, 0.0, 0.0, 1.0


@kernel
def serial_body_poses(q, robot, B):
    """Body poses B (n + 1, 4, 4) of the serial robot at joints q (n,): B[0] the root,
    B[j + 1] the child of joint j (the forward kinematics of the solver's step, alone).
    """
    E = np.empty((3, 3))
    L = np.empty((4, 4))
    _forward(q, robot, B, E, L)


@njit(cache=True, inline='always')
def _copy44(T, c, out):
    """Out = T[c] (T (C, 4, 4)), element by element: no view."""
    for r in range(4):
        for k in range(4):
            out[r, k] = T[c, r, k]


@njit(cache=True, inline='always')
def _chain_frame(T_base, c, v, off, L, out):
    """End frame of circuit c's 3P3R chain, T_base[c] Trans(v[off:off+3]) Rx Ry Rz(v[off+3:
    off+6]) (T_base (C, 4, 4)).

    L: 4x4 scratch.
    """
    rxyz_matrix_into(v[off + 3], v[off + 4], v[off + 5], L)
    L[0, 3] = v[off]
    L[1, 3] = v[off + 1]
    L[2, 3] = v[off + 2]
    L[3, 0] = 0.0
    L[3, 1] = 0.0
    L[3, 2] = 0.0
    L[3, 3] = 1.0
    _body_mul44(T_base, c, L, out)


@njit(cache=True, inline='always')
def _screws_3p3r(T, v, off, out, col, sign, row0, prism_first):
    """Write sign * Ad(T) * (3P3R screws at v[off:off+6]) into out[row0:row0+6, col:col+6].

    v[off:off+6] is (px, py, pz, rx, ry, rz) when prism_first (a virtual chain: columns px, py,
    pz, rx, ry, rz) and (rx, ry, rz, px, py, pz) otherwise (an error chain, the order of q_e).
    """
    pp = off if prism_first else off + 3
    rr = off + 3 if prism_first else off
    rx, ry = v[rr], v[rr + 1]
    cx, sx, cy, sy = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry)
    R = T
    # the point p (local) in the base frame, shared by the three rotations
    p0, p1, p2 = v[pp], v[pp + 1], v[pp + 2]
    P0 = R[0, 0] * p0 + R[0, 1] * p1 + R[0, 2] * p2 + T[0, 3]
    P1 = R[1, 0] * p0 + R[1, 1] * p1 + R[1, 2] * p2 + T[1, 3]
    P2 = R[2, 0] * p0 + R[2, 1] * p1 + R[2, 2] * p2 + T[2, 3]
    for k in range(3):
        # rotation k about w_k through p (local), then to the base: w = R w_k, v = (Rp + t) x w;
        # the local axes w_k are the columns of [[1, 0, sy], [0, cx, -sx cy], [0, sx, cx cy]]
        if k == 0:
            a0, a1, a2 = 1.0, 0.0, 0.0
        elif k == 1:
            a0, a1, a2 = 0.0, cx, sx
        else:
            a0, a1, a2 = sy, -sx * cy, cx * cy
        w0 = R[0, 0] * a0 + R[0, 1] * a1 + R[0, 2] * a2
        w1 = R[1, 0] * a0 + R[1, 1] * a1 + R[1, 2] * a2
        w2 = R[2, 0] * a0 + R[2, 1] * a1 + R[2, 2] * a2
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


@njit(cache=True, inline='always')
def _error_vector(E, qe, off):
    rxyz_angles_into(E, qe, off)
    qe[off + 3] = E[0, 3]
    qe[off + 4] = E[1, 3]
    qe[off + 5] = E[2, 3]


@kernel
def _net(T_base, end, T_end, prim, sec):
    return Net(T_base, end, T_end, prim, sec)


def new_net(T_base: np.ndarray, end: np.ndarray, T_end: np.ndarray, prim: np.ndarray,
            sec: np.ndarray) -> Net:
    """A :class:`structs.Net` of these arrays (in compiled code, one reference); Python reads
    the same arrays as its attributes (``net.T_base``), which the kernels change in place.
    """
    return made(_net, NET_FIELDS, (T_base, end, T_end, prim, sec), (F8, I8, F8, I8, I8))


@kernel
def _robot(Ro, o, ax, kind, pitch):
    return Robot(Ro, o, ax, kind, pitch)


def new_robot(Ro: np.ndarray, o: np.ndarray, ax: np.ndarray, kind: np.ndarray,
              pitch: np.ndarray) -> Robot:
    """A :class:`structs.Robot` of these arrays, which Python reads as its attributes."""
    return made(_robot, ROBOT_FIELDS, (Ro, o, ax, kind, pitch), (F8, F8, F8, I8, F8))


@kernel
def evaluate(q, robot, net, N, qe, Ne, B):
    """Fill N (6C, n + 6C), q_e (6C,), N_e (6C, 6C) and body poses B (n + 1, 4, 4) at q."""
    ws = workspace(q.shape[0], 6 * net.end.shape[0])
    _evaluate(q, robot, net, B, ws)
    # element by element: an array's slice assignment compiles numpy's shape-error message
    wN, wqe, wNe = ws.N, ws.qe, ws.Ne
    for r in range(N.shape[0]):
        qe[r] = wqe[r]
        for c in range(N.shape[1]):
            N[r, c] = wN[r, c]
        for c in range(Ne.shape[1]):
            Ne[r, c] = wNe[r, c]


@inner
def _evaluate(q, robot, net, B, ws):
    """N (6C, n + 6C), q_e (6C,), N_e (6C, 6C) into ws (:func:`workspace`) and the body poses
    into B at q, on ws's scratch 4x4 matrices: no allocation, no view.
    """
    N, qe, Ne, L, C, F, E = ws.N, ws.qe, ws.Ne, ws.L, ws.C, ws.F, ws.E
    ax, kind, pitch, end = robot.ax, robot.kind, robot.pitch, net.end
    n, circuits = kind.shape[0], end.shape[0]
    M = 6 * circuits
    _forward(q, robot, B, E, L)
    for r in range(M):
        for c in range(N.shape[1]):
            N[r, c] = 0.0
    for j in range(n):
        b = j + 1
        w0 = B[b, 0, 0] * ax[j, 0] + B[b, 0, 1] * ax[j, 1] + B[b, 0, 2] * ax[j, 2]
        w1 = B[b, 1, 0] * ax[j, 0] + B[b, 1, 1] * ax[j, 1] + B[b, 1, 2] * ax[j, 2]
        w2 = B[b, 2, 0] * ax[j, 0] + B[b, 2, 1] * ax[j, 1] + B[b, 2, 2] * ax[j, 2]
        if kind[j] == 1:
            xi = (0.0, 0.0, 0.0, w0, w1, w2)
        else:
            h = pitch[j] if kind[j] == 2 else 0.0
            p0, p1, p2 = B[b, 0, 3], B[b, 1, 3], B[b, 2, 3]
            xi = (w0, w1, w2, p1 * w2 - p2 * w1 + h * w0, p2 * w0 - p0 * w2 + h * w1,
                  p0 * w1 - p1 * w0 + h * w2)
        for r in range(6):
            N[r, j] = xi[r]           # circuit 1 (the tool) passes every joint
        for c in range(1, circuits):
            if j < end[c]:            # joint j is on the path from the root to body end[c]
                for r in range(6):
                    N[6 * c + r, j] = xi[r]
    for c in range(circuits):
        off = 6 * c
        _copy44(net.T_base, c, F)
        _screws_3p3r(F, q, n + off, N, n + off, -1.0, off, True)
    for r in range(M):
        for c in range(M):
            Ne[r, c] = 0.0
    for c in range(circuits):
        # the end frame through the robot, seen from the chain's end
        off = 6 * c
        _chain_frame(net.T_base, c, q, n + off, L, C)
        _copy44(net.T_end, c, E)
        _body_mul44(B, end[c], E, F)
        _inv_mul44(C, F, E)
        _error_vector(E, qe, off)
        _screws_3p3r(C, qe, off, Ne, off, 1.0, off, False)


@inner
def _closure(qe):
    """The largest closure position (m) and orientation (rad) error over the circuits."""
    pos = 0.0
    rot = 0.0
    for c in range(qe.shape[0] // 6):
        a = math.sqrt(qe[6 * c] ** 2 + qe[6 * c + 1] ** 2 + qe[6 * c + 2] ** 2)
        b = math.sqrt(qe[6 * c + 3] ** 2 + qe[6 * c + 4] ** 2 + qe[6 * c + 5] ** 2)
        rot = max(rot, a)
        pos = max(pos, b)
    return pos, rot


@kernel
def lu_solve(A, b, LU, piv, x):
    """Solve A x = b, A (M, M) (N_s), by Gaussian elimination with partial pivoting (LAPACK
    dgesv's pivots) on LU (M * M,), A's copy row by row; False when a pivot is 0 (A singular) or
    not finite, or the sizes do not match.
    """
    M = A.shape[0]
    if A.shape[1] != M or b.shape[0] != M or LU.shape[0] < M * M or x.shape[0] < M:
        return False
    if M == 12:
        # the Roboturb's two circuits: with the size a literal the compiler unrolls the loops
        # over a flat copy whose strides it knows (0.6 us a point of free mode)
        return _eliminate(A, b, LU, piv, x, 12)
    return _eliminate(A, b, LU, piv, x, M)


@njit(cache=True, inline='always')
def _eliminate(A, b, LU, piv, x, M):
    """:func:`lu_solve`'s elimination and back substitution for A (M, M)."""
    for r in range(M):
        x[r] = b[r]
        for c in range(M):
            LU[r * M + c] = A[r, c]
    for k in range(M):
        p = k
        big = abs(LU[k * M + k])
        for r in range(k + 1, M):
            v = abs(LU[r * M + k])
            if v > big:
                big, p = v, r
        if not (big > 0.0 and math.isfinite(big)):
            return False
        piv[k] = p
        if p != k:
            for c in range(M):
                LU[k * M + c], LU[p * M + c] = LU[p * M + c], LU[k * M + c]
            x[k], x[p] = x[p], x[k]
        inv = 1.0 / LU[k * M + k]
        for r in range(k + 1, M):
            f = LU[r * M + k] * inv
            if f != 0.0:
                for c in range(k + 1, M):
                    LU[r * M + c] -= f * LU[k * M + c]
                x[r] -= f * x[k]
    for k in range(M - 1, -1, -1):
        s = x[k]
        for c in range(k + 1, M):
            s -= LU[k * M + c] * x[c]
        x[k] = s / LU[k * M + k]
    return True


@inner
def _runtime_false(q):
    """False, known only at run time: a literal False argument makes numba compile the callee
    once more, for that literal (a callee's types come from its first call's arguments).
    """
    return q.shape[0] < 0


@inner
def workspace(m, rows):
    """Scratch arrays of :func:`integrate_ws` for a state of m joints and ``rows`` = 6 C
    constraint rows: N, q_e, N_e, four 4x4 matrices, the elimination's buffer and pivots, the
    right-hand side and the secondary step.
    """
    return Scratch(np.empty((rows, m)), np.empty(rows), np.empty((rows, rows)),
                   np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4)), np.empty((4, 4)),
                   np.empty(rows * rows), np.empty(rows, dtype=np.int64), np.empty(rows),
                   np.empty(rows))


@kernel
def integrate(q, dq_p, robot, net, step, Ns_out, B):
    """Algorithm 2 for one primary displacement dq_p (7,), in place on q.

    Eq. 6.16 from the current state, then eq. 6.17 until max closure error <= step.tol.
    Returns (status, iterations, closure position error m, closure orientation error rad); on
    return N_s of the final state is in Ns_out and the body poses in B.
    """
    return integrate_ws(q, dq_p, robot, net, step, Ns_out, B,
                        workspace(q.shape[0], net.sec.shape[0]), _runtime_false(q))


@inner
def integrate_ws(q, dq_p, robot, net, step, Ns_out, B, ws, evaluated):
    """:func:`integrate` on the scratch arrays ``ws`` of :func:`workspace`: no allocation.

    ``evaluated``: ws (N, q_e, N_e) and B already hold this network at q (the last call ended
    here with OK): the first evaluation is skipped, as it would give the same values.
    """
    N, qe, Ne = ws.N, ws.qe, ws.Ne
    LU, piv, rhs, dq_s = ws.LU, ws.piv, ws.rhs, ws.dq_s
    prim, sec, ke_dt = net.prim, net.sec, step.ke_dt
    M = sec.shape[0]                        # 6 C rows, as many secondary joints
    if not evaluated:
        _evaluate(q, robot, net, B, ws)
    it = 0
    while True:
        for r in range(M):
            s = 0.0
            for k in range(M):
                s += Ne[r, k] * (ke_dt * qe[k])
            rhs[r] = s
        if it == 0:
            for r in range(M):
                s = 0.0
                for k in range(prim.shape[0]):
                    s += N[r, prim[k]] * dq_p[k]
                rhs[r] += s
        for r in range(M):
            for k in range(M):
                Ns_out[r, k] = N[r, sec[k]]
        if not lu_solve(Ns_out, rhs, LU, piv, dq_s):
            return SINGULAR, it, np.inf, np.inf
        if it == 0:
            for k in range(prim.shape[0]):
                q[prim[k]] += dq_p[k]
        for k in range(M):
            q[sec[k]] -= dq_s[k]
        it += 1
        _evaluate(q, robot, net, B, ws)
        pos, rot = _closure(qe)
        if not (math.isfinite(pos) and math.isfinite(rot)):
            return NONFINITE, it, pos, rot
        if max(pos, rot) <= step.tol:
            for r in range(M):
                for k in range(M):
                    Ns_out[r, k] = N[r, sec[k]]
            return OK, it, pos, rot
        if it >= step.max_iter:
            return CAP, it, pos, rot
