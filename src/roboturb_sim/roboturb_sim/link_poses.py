"""Forward kinematics of an arm's links for the compiled dynamics (one home for the Newton-Euler,
CRBA/ABA and operational-space code): each joint frame's rotation and origin in the base frame.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.kernels import axis_rotation


@njit(cache=True)
def link_poses(oR, op, ax, prism, q, R, p):
    """Link rotations R (n, 3, 3) and origins p (n, 3) in the base frame, written in place."""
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
            R[k] = Ro
            for i in range(3):
                tmp[i] = a[i] * q[k]
            for i in range(3):
                p[k, i] += Ro[i, 0] * tmp[0] + Ro[i, 1] * tmp[1] + Ro[i, 2] * tmp[2]
        else:
            axis_rotation(a, q[k], E)
            for i in range(3):
                for j in range(3):
                    R[k, i, j] = Ro[i, 0] * E[0, j] + Ro[i, 1] * E[1, j] + Ro[i, 2] * E[2, j]
