"""The driver's control loop in free space, compiled (seed 000, chapter 3): the control law at
the encoders' measured joints, the plant integrated by RK4 at the control rate, the limits and
the protective stop checked after every step.
"""

from __future__ import annotations

import numpy as np

from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import quantize

from .articulated import aba
from .dynamics import rk4_of, rk4_step, rnea
from .loop_status import DONE, RUNNING, command_status, step_status
from .reference import reference_at

# control laws (seed 000): eq. 3.17, the PD inside D (error dynamics e'' + Kd e' + Kp e = 0);
# eq. 3.20, computed torque tau = D qdd_r + h + c plus a joint PD outside D (D e'' + Kd e' +
# Kp e = 0: gains in N m/rad); PD with gravity compensation
EQ_3_17, EQ_3_20, PD = 0, 2, 1
CONTROLLERS = {'eq_3_17': EQ_3_17, 'linearizing': EQ_3_17, 'eq_3_20': EQ_3_20, 'pd': PD}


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
    done = reference_at(plan[0], plan[1], plan[2], t, qr, vr, ar)
    v = np.empty(n)
    for j in range(n):
        qm[j] = quantize(q[j], counts[j])
        v[j] = ar[j] + kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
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
    against the analytic error dynamics). guard: the protective stop's walls
    (:func:`loop_status.guard_status`), checked after every step. Returns (status, steps done,
    time).
    """
    steps, dt, t = clock
    q, qd = state
    P = models[0]
    emax, tol = limits[3], limits[4]
    out_u, out_err = out
    n = q.shape[0]
    Rg = np.empty((n, 3, 3))
    pg = np.empty((n, 3))
    scratch = (np.empty(n), np.empty(n), np.empty(n), np.empty(n))     # qr, vr, ar, qm
    qr, qm = scratch[0], scratch[3]
    reached = False
    for s in range(steps):
        u, done = _control(t, q, qd, plan, models[1], law, scratch)
        status = command_status(qr, qm, u, tol, emax, out_err, out_u)
        if status != RUNNING:
            return status, s, t
        if continuous:
            qn, vn, _ = _rk4_controlled((P, plan, models[1], law, scratch), t, q, qd, dt)
        else:
            qn, vn = rk4_step(P, q, qd, u, dt)
        status, made, t = step_status(state, (qn, vn), limits, P, guard, (Rg, pg),
                                      (s, t, dt))
        if status != RUNNING:
            return status, made, t
        reached = reached or done
    return (DONE if reached else RUNNING), steps, t
