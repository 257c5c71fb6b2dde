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
def servo_acceleration(plan, t, q, qd, kp, kd, counts, scratch):
    """The reference at time t and the outer loop's acceleration v = qdd_r + Kd (qd_r - qd) +
    Kp (q_r - q_m) at the encoders' joints q_m (eq. 3.17), (n,) each: plan = (times, coeffs,
    final) of the reference; scratch = (qr, vr, ar, qm), the reference and q_m written.
    Returns (v, whether the reference has ended).
    """
    qr, vr, ar, qm = scratch
    done = reference_at(plan[0], plan[1], plan[2], t, qr, vr, ar)
    v = np.empty(q.shape[0])
    for j in range(q.shape[0]):
        qm[j] = quantize(q[j], counts[j])
        v[j] = ar[j] + kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
    return v, done


@inner
def _control(t, q, qd, plan, ctrl, law, scratch):
    """Control torque at time t for state (q, qd) (measured through the encoders): plan =
    (times, coeffs, final) of the reference; ctrl: the controller's model (ArmArrays); law =
    (mode, kp, kd, M0, counts); scratch = (qr, vr, ar, qm), the reference and the measured
    joints written. Returns (torque, whether the reference has ended).
    """
    mode, kp, kd, M0, counts = law
    qr, vr, ar, qm = scratch
    n = q.shape[0]
    v, done = servo_acceleration(plan, t, q, qd, kp, kd, counts, scratch)
    if mode == EQ_3_17:
        u = rnea(ctrl, qm, qd, v)
    elif mode == EQ_3_20:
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
    continuous-time controller): ctx = (plant, plan, controller, law, scratch) as
    :func:`_control`'s; an ``accel`` of :func:`roboturb_sim.dynamics.rk4_of`.
    """
    P, plan, ctrl, law, scratch = ctx
    u, _ = _control(t, q, qd, plan, ctrl, law, scratch)
    return aba(P, q, qd, u), 0.0


_rk4_controlled = rk4_of(_controlled)


@njit(cache=True, inline='always')
def _free_step(ctx, t, q, qd, dt):
    """One control step in free space (a ``step`` of :func:`loop_status.steps_of`): ctx =
    (plant, plan, controller, law, (emax, tol), (u, err), continuous, scratch) as
    :func:`run_steps`' arguments; the command's effort and tracking checked before the plant
    integrates it.
    """
    P, plan, ctrl, law, (emax, tol), (out_u, out_err), continuous, scratch = ctx
    u, done = _control(t, q, qd, plan, ctrl, law, scratch)
    status = command_status(scratch[0], scratch[3], u, tol, emax, out_err, out_u)
    if status != RUNNING:
        return status, q, qd, done
    if continuous:
        qn, vn, _ = _rk4_controlled((P, plan, ctrl, law, scratch), t, q, qd, dt)
    else:
        qn, vn = rk4_step(P, q, qd, u, dt)
    return RUNNING, qn, vn, done


_free_steps = steps_of(_free_step)


# nogil: the hold test runs it on a copy in another thread than the control loop's
@kernel(nogil=True)
def run_steps(clock, state, plan, models, law, limits, out, continuous, guard):
    """Advance clock = (steps, dt, t) control steps from simulated time t (state = (q, qd),
    changed in place).

    plan = (times, coeffs, final) of the reference; models = (plant, controller) (ArmArrays);
    law = (mode, kp, kd, M0, counts); limits = (lower, upper, vmax, emax, tol); out = (u: last
    torques, err: max |e|). The digital controller (continuous = False) holds its torque over
    each step (zero-order hold) while RK4 integrates the plant; continuous = True evaluates the
    control law in every RK4 stage (an ideal continuous-time controller, for validation
    against the analytic error dynamics). guard = (walls, state, reach): the protective
    stop's (:func:`loop_status.guard_status`), watched after every step. Returns (status, steps
    done, time).
    """
    n = state[0].shape[0]
    scratch = (np.empty(n), np.empty(n), np.empty(n), np.empty(n))     # qr, vr, ar, qm
    ctx = (models[0], plan, models[1], law, (limits[3], limits[4]), out, continuous, scratch)
    return _free_steps(clock, state, ctx, limits, models[0], guard)
