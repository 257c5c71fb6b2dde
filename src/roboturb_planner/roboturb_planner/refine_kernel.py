"""Gauss-Newton onto the intersection curve of two Bézier networks, compiled (numba, no GIL).

The refinement of :func:`roboturb_planner.intersection.refine_points`: per point, the minimum-
norm step of the 3 x 4 system [A_u A_v -B_u -B_v] d = B - A (seed 001, §2.3: the surfaces'
first derivatives from the Bernstein basis, eq. 2.5-2.6). numpy's version builds (N, 12, 4)
arrays per step and took ~0.9 s of the boundary at eps = 0.01 mm; this one keeps each point in
registers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline='always')
def _basis(s, b, d):
    """Cubic Bernstein values b (4,) and first derivatives d (4,) at s."""
    t = 1.0 - s
    b[0], b[1], b[2], b[3] = t * t * t, 3.0 * s * t * t, 3.0 * s * s * t, s * s * s
    d[0], d[1], d[2], d[3] = (-3.0 * t * t, 3.0 * t * t - 6.0 * s * t, 6.0 * s * t - 3.0 * s * s,
                              3.0 * s * s)


@njit(cache=True, nogil=True)
def _surface(nets, u, v, S, Su, Sv, bu, du, bv, dv):
    """S, S_u, S_v (3,) of the network ``nets`` (rows-1, cols-1, 4, 4, 3) at (u, v), the
    parameters clipped to the domain as BezierNetwork._locate does.
    """
    pr, pc = nets.shape[0], nets.shape[1]
    u = min(max(u, 0.0), float(pc))
    v = min(max(v, 0.0), float(pr))
    j = min(int(math.floor(u)), pc - 1)
    i = min(int(math.floor(v)), pr - 1)
    _basis(u - j, bu, du)
    _basis(v - i, bv, dv)
    for k in range(3):
        s = 0.0
        su = 0.0
        sv = 0.0
        for a in range(4):
            rb = 0.0
            rd = 0.0
            for b in range(4):
                c = nets[i, j, a, b, k]
                rb += c * bv[b]
                rd += c * dv[b]
            s += bu[a] * rb
            su += du[a] * rb
            sv += bu[a] * rd
        S[k], Su[k], Sv[k] = s, su, sv


@njit(cache=True, nogil=True)
def gauss_newton(nets_a, nets_b, ua, ub, steps, pa, pb):
    """In place on ua, ub (N, 2): ``steps`` minimum-norm Gauss-Newton steps onto A(ua) = B(ub);
    the points A(ua), B(ub) reached into pa, pb (N, 3).

    Step d = J^T (J J^T + 1e-18 I)^-1 (B - A), J = [A_u A_v -B_u -B_v] (3 x 4); the 3 x 3
    system solved by Cramer's rule on its symmetric matrix.
    """
    SA, Au, Av = np.empty(3), np.empty(3), np.empty(3)
    SB, Bu, Bv = np.empty(3), np.empty(3), np.empty(3)
    bu, du, bv, dv = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    J = np.empty((3, 4))
    M = np.empty((3, 3))
    r = np.empty(3)
    for p in range(ua.shape[0]):
        for _ in range(steps):
            _surface(nets_a, ua[p, 0], ua[p, 1], SA, Au, Av, bu, du, bv, dv)
            _surface(nets_b, ub[p, 0], ub[p, 1], SB, Bu, Bv, bu, du, bv, dv)
            for k in range(3):
                r[k] = SB[k] - SA[k]
                J[k, 0], J[k, 1], J[k, 2], J[k, 3] = Au[k], Av[k], -Bu[k], -Bv[k]
            for a in range(3):
                for b in range(3):
                    M[a, b] = (J[a, 0] * J[b, 0] + J[a, 1] * J[b, 1] + J[a, 2] * J[b, 2]
                               + J[a, 3] * J[b, 3]) + (1e-18 if a == b else 0.0)
            c00 = M[1, 1] * M[2, 2] - M[1, 2] * M[2, 1]
            c01 = M[1, 2] * M[2, 0] - M[1, 0] * M[2, 2]
            c02 = M[1, 0] * M[2, 1] - M[1, 1] * M[2, 0]
            det = M[0, 0] * c00 + M[0, 1] * c01 + M[0, 2] * c02
            if not (det != 0.0 and math.isfinite(det)):
                break
            # x = M^-1 r by the adjugate (M is symmetric, so its cofactor matrix is too)
            c11 = M[0, 0] * M[2, 2] - M[0, 2] * M[2, 0]
            c12 = M[0, 1] * M[2, 0] - M[0, 0] * M[2, 1]
            c22 = M[0, 0] * M[1, 1] - M[0, 1] * M[1, 0]
            x0 = (c00 * r[0] + c01 * r[1] + c02 * r[2]) / det
            x1 = (c01 * r[0] + c11 * r[1] + c12 * r[2]) / det
            x2 = (c02 * r[0] + c12 * r[1] + c22 * r[2]) / det
            ua[p, 0] += J[0, 0] * x0 + J[1, 0] * x1 + J[2, 0] * x2
            ua[p, 1] += J[0, 1] * x0 + J[1, 1] * x1 + J[2, 1] * x2
            ub[p, 0] += J[0, 2] * x0 + J[1, 2] * x1 + J[2, 2] * x2
            ub[p, 1] += J[0, 3] * x0 + J[1, 3] * x1 + J[2, 3] * x2
        _surface(nets_a, ua[p, 0], ua[p, 1], SA, Au, Av, bu, du, bv, dv)
        _surface(nets_b, ub[p, 0], ub[p, 1], SB, Bu, Bv, bu, du, bv, dv)
        for k in range(3):
            pa[p, k] = SA[k]
            pb[p, k] = SB[k]
