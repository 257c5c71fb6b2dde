"""The driver's control loop in free space, compiled (seed 000, chapter 3): the control law at
the encoders' measured joints, the plant integrated by RK4 at the control rate, the limits and
the protective stop checked after every step.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import quantize

from .articulated import aba
from .dynamics import rk4_of, rk4_step, rnea
from .loop_status import RUNNING, command_status, steps_of
from .reference import reference_at

# control laws (seed 000): eq. 3.17, the PD inside D (error dynamics e'' + Kd e' + Kp e = 0);
# eq. 3.20, computed torque tau = D qdd_r + h + c plus a joint PD outside D (D e'' + Kd e' +
# Kp e = 0: gains in N m/rad); PD with gravity compensation
EQ_3_17, EQ_3_20, PD = 0, 2, 1
CONTROLLERS = {'eq_3_17': EQ_3_17, 'linearizing': EQ_3_17, 'eq_3_20': EQ_3_20, 'pd': PD}


@njit(cache=True, inline='always')
def servo_acceleration(L, t, q, qd):
    """The reference at time t and the outer loop's acceleration v = qdd_r + Kd (qd_r - qd) +
    Kp (q_r - q_m) at the encoders' joints q_m (eq. 3.17), (n,) each, for the loop call L
    (:class:`structs.Loop`: its reference and gains; the reference written to L.qr, L.vr,
    L.ar, q_m to L.qm). Returns (v, whether the reference has ended).
    """
    qr, vr, ar, qm, kp, kd, counts = L.qr, L.vr, L.ar, L.qm, L.kp, L.kd, L.counts
    done = reference_at(L.times, L.coeffs, L.final, t, qr, vr, ar)
    v = np.empty(q.shape[0])
    for j in range(q.shape[0]):
        qm[j] = quantize(q[j], counts[j])
        v[j] = ar[j] + kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
    return v, done


@inner
def _control(t, q, qd, L, ctrl):
    """Control torque at time t for state (q, qd) (measured through the encoders): L the loop
    call (:class:`structs.Loop`: the law L.mode, its gains, the reference; the reference and
    the measured joints written); ctrl: the controller's model (:class:`structs.Arm`).
    Returns (torque, whether the reference has ended).
    """
    kp, kd, M0 = L.kp, L.kd, L.M0
    qr, vr, ar, qm = L.qr, L.vr, L.ar, L.qm
    n = q.shape[0]
    v, done = servo_acceleration(L, t, q, qd)
    if L.mode == EQ_3_17:
        u = rnea(ctrl, qm, qd, v)
    elif L.mode == EQ_3_20:
        u = rnea(ctrl, qm, qd, ar)                          # tau(q), eq. 3.19
        for j in range(n):
            u[j] += kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
    else:
        zero = np.zeros(n)
        u = rnea(ctrl, qm, zero, zero)                      # gravity compensation
        for j in range(n):
            u[j] += M0[j] * (kp[j] * (qr[j] - qm[j]) + kd[j] * (vr[j] - qd[j]))
    return u, done


@inner
def _controlled(ctx, t, q, qd):
    """The plant's acceleration with the control law evaluated at (t, q, qd) (an ideal
    continuous-time controller): ctx = (plant, L, ctrl) as :func:`_control`'s; an ``accel``
    of :func:`roboturb_sim.dynamics.rk4_of`.
    """
    P, L, ctrl = ctx
    u, _ = _control(t, q, qd, L, ctrl)
    return aba(P, q, qd, u), 0.0


_rk4_controlled = rk4_of(_controlled)


@njit(cache=True, inline='always')
def _free_step(L, P, ctrl, t, q, qd, dt):
    """One control step in free space (a ``step`` of :func:`loop_status.steps_of`); the
    command's effort and tracking checked before the plant integrates it.
    """
    u, done = _control(t, q, qd, L, ctrl)
    status = command_status(L.qr, L.qm, u, L.tol, L.emax, L.err, L.u)
    if status != RUNNING:
        return status, q, qd, done
    if L.continuous:
        qn, vn, _ = _rk4_controlled((P, L, ctrl), t, q, qd, dt)
    else:
        qn, vn = rk4_step(P, q, qd, u, dt)
    return RUNNING, qn, vn, done


_free_steps = steps_of(_free_step)


# nogil: the hold test runs it on a copy in another thread than the control loop's
@kernel(nogil=True)
def run_steps(clock, state, L, plant, ctrl, watch):
    """Advance clock = (steps, dt, t) control steps from simulated time t (state = (q, qd),
    changed in place).

    L: the call (:func:`loop_status.new_loop`: the reference, the law L.mode (EQ_3_17, EQ_3_20,
    PD) and its gains, the limits; the last torques L.u and the largest |e| L.err written);
    plant, ctrl: the plant's and the controller's models (:class:`structs.Arm`). The digital
    controller (L.continuous = 0) holds its torque over each step (zero-order hold) while RK4
    integrates the plant; L.continuous = 1 evaluates the control law in every RK4 stage (an
    ideal continuous-time controller, for validation against the analytic error dynamics).
    watch: the protective stop's watched points and walls (:func:`loop_status.guard_status`),
    checked after every step. Returns (status, steps done, time).
    """
    return _free_steps(clock, state, L, plant, ctrl, watch)
