"""The control laws of the driver's contact loop, compiled (seed 002; issue: force control).

Both act on the torch tip with task velocities (v; omega) and the geometric Jacobian J (6, n)
of the redundant arm (n = 7), mapped back to joints by the inertia-weighted inverse
J# = D^-1 J^T (J D^-1 J^T)^-1, whose null space I - J# J (the rail/elbow self-motion) exerts no
task force and keeps the joint-space regulation of the trajectory:

* :func:`hybrid_torque`: hybrid position/force control by feedback compensation (eq. 24-29);
* :func:`impedance_torque`: active impedance in operational space (eq. 18, with the desired
  acceleration: closed loop M_d y_e'' + D_d y_e' + K_d y_e = F, eq. 7), the compiled form of
  :func:`roboturb_bringup.studies.force_laws.impedance_torque`.

Both laws are inlined into the contact loop, their one caller (a function compiled on its own
is a library that links, optimizes and emits again the code of all it calls; bench/README.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import point_jacobian_into, rotation_error_into, spd_solve

from .articulated import crba
from .dynamics import rnea


@kernel
def tip_state(P, q, tool, J6):
    """(tip position (3,), rotation of the last link (3, 3)) for tool = [tip in the last link
    (3), torch axis in the last link (3)], and the tip's geometric Jacobian J6 (6, n), rows
    (v; omega) (written; :func:`roboturb_description.kernels.point_jacobian_into`).
    """
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    tip = point_jacobian_into(P.oR, P.op, P.ax, P.prism, q, tool[:3], R, p, J6)
    return tip, R[n - 1].copy()


@inner
def tip_jacobian6(P, q, tool, J6):
    """(tip position (3,), torch axis (3,)) and J6 (written), as :func:`tip_state`."""
    tip, R = tip_state(P, q, tool, J6)
    return tip, R @ tool[3:6]



@njit(cache=True, inline='always')
def hybrid_torque(ctrl, qm, qd, v, tool, sensed, force, state, dt, J6):
    """Eq. 24-29 on the linearizing law: the commanded motion in the task space, its component
    along the torch axis (the force direction, at the measured joints) removed (S_p), back to
    joints by the inertia-weighted inverse J# = D^-1 J^T (J D^-1 J^T)^-1, so that the torque D
    v exerts task forces only in the selected directions (the null space, the rail/elbow self-
    motion, keeps its joint-space regulation through I - J# J, which exerts no task force);
    along the axis f_cmd = f_d + k_fi int(f_d - f) dt and a damping. The measured force across
    the axis (friction) is compensated, -J^T F_t, as the impedance law's -J^T F (eq. 18):
    uncompensated, 6 N of friction at 20 N acts on the light wrist joints through the 0.3 m
    torch and breaks the path tolerance. Advances the force integral state[0] once contact was
    made (state[1]). sensed = (F_meas (3,), f_meas): the sensor's force and its normal part.
    """
    F_meas, f_meas = sensed
    _, axis = tip_jacobian6(ctrl, qm, tool, J6)
    nrm = -axis
    D = crba(ctrl, qm)
    DiJt = spd_solve(D, np.ascontiguousarray(J6.T))
    y = J6 @ v
    vn_cmd = nrm[0] * y[0] + nrm[1] * y[1] + nrm[2] * y[2]
    ys = y.copy()
    for i in range(3):
        ys[i] -= vn_cmd * nrm[i]
    v = v + (DiJt @ spd_solve(J6 @ DiJt, (ys - y).reshape((6, 1))))[:, 0]
    u = rnea(ctrl, qm, qd, v)
    if state[1] > 0.0:
        state[0] += (force[0] - f_meas) * dt
    f_cmd = force[0] + force[1] * state[0]
    Jn = J6[:3].T @ nrm                          # joint torque per newton along n
    F_t = F_meas - (nrm[0] * F_meas[0] + nrm[1] * F_meas[1] + nrm[2] * F_meas[2]) * nrm
    # push along -n with f_cmd, damp along n, cancel the tangential force
    return u - Jn * (f_cmd + force[2] * (Jn @ qd)) - J6[:3].T @ F_t


@inner
def jdot_qdot(P, q, qd, tool, J6):
    """J'(q, qd) qd (6,) by a directional difference of J along qd (J6: scratch)."""
    speed = np.sqrt(np.sum(qd * qd))
    if speed < 1e-12:
        return np.zeros(6)
    h = 1e-7 / speed
    tip_state(P, q, tool, J6)
    a = J6 @ qd
    tip_state(P, q + h * qd, tool, J6)
    return (J6 @ qd - a) / h


@njit(cache=True, inline='always')
def impedance_torque(ctrl, qm, qd, ref, v, tool, F_meas, imp, jac):
    """Operational-space active impedance (seed 002 eq. 18, corrected: the desired acceleration
    enters, M_y = J^-T H J^-1 of eq. 16 is never formed): the tip's target is the reference
    posture's, y_d = FK(q_r), y_d' = J(q_r) q_r', y_d'' = J(q_r) q_r'' + J'(q_r) q_r';
    y'' = y_d'' - M_d^-1 (D_d y_e' + K_d y_e - F) with y_e = (p - p_d; rotation error) and
    F = (F_meas; 0) the sensor's force on the tip; qdd = J# (y'' - J' qd) + (I - J# J) v (v: the
    joint law's acceleration, kept in the null space); tau = D qdd + h - J^T F (the plant is
    D qdd + h = tau + J^T F). ref = (q_r, q_r', q_r''); imp = [M_d (6), D_d (6), K_d (6)]
    diagonals; jac = (J6, Jr): scratch for the Jacobians at the measured and the reference
    joints.
    """
    qr, vr, ar = ref
    J6, Jr = jac
    n = qm.shape[0]
    p_d, R_d = tip_state(ctrl, qr, tool, Jr)
    yd_d = Jr @ vr
    ydd_d = Jr @ ar + jdot_qdot(ctrl, qr, vr, tool, Jr)
    jdq = jdot_qdot(ctrl, qm, qd, tool, J6)
    p, R = tip_state(ctrl, qm, tool, J6)
    e = np.empty(6)
    for r in range(3):
        e[r] = p[r] - p_d[r]
    rotation_error_into(R, R_d, e, 3)
    ed = J6 @ qd - yd_d
    a = np.empty(6)
    for i in range(6):
        f = F_meas[i] if i < 3 else 0.0
        a[i] = ydd_d[i] - (imp[6 + i] * ed[i] + imp[12 + i] * e[i] - f) / imp[i] - jdq[i]
    D = crba(ctrl, qm)
    DiJt = spd_solve(D, np.ascontiguousarray(J6.T))
    L = J6 @ DiJt
    qdd = v + (DiJt @ spd_solve(L, (a - J6 @ v).reshape((6, 1))))[:, 0]  # J# a + (I - J# J) v
    u = rnea(ctrl, qm, qd, qdd)
    F6 = np.zeros(n)
    for k in range(n):
        F6[k] = J6[0, k] * F_meas[0] + J6[1, k] * F_meas[1] + J6[2, k] * F_meas[2]
    return u - F6
