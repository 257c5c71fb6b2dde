"""The driver's compiled control loop with the tool in contact with a compliant surface
(seed 002; issue: force control).

The true surface is a height field (:mod:`roboturb_sim.surfaces`: a plane, the blade) with
normal stiffness, damping and Coulomb friction acting on the torch tip (as
:class:`roboturb_sim.contact.CompliantSurface`); the plant integrates
qdd = ABA(tau + J^T F_contact) by RK4, the contact force re-evaluated in every stage. Three
control laws on the same loop (:mod:`roboturb_sim.contact_laws`):

* position: the linearizing law of eq. 3.17 (seed 000) on the joint trajectory; the surface only
  pushes back (what a position-controlled arm does on a surface that is not where the plan
  assumed it);
* hybrid (seed 002 eq. 24-29 on the linearizing law): position on the surface tangents and the
  orientation, along the torch axis (the planned torch axis is the scan's normal) the integral
  force law f_cmd = f_d + k_fi int(f_d - f) dt (eq. 28, integrated in the task space) plus a
  damping; f is the wrist sensor's force along the torch axis (true force plus Gaussian noise);
  the integral starts at the first contact (no wind-up on the approach);
* impedance (eq. 18): the tip behaves as the target mass-spring-damper about the reference's
  tip pose under the contact force.

Faults (the arm then holds): effort limit, force above f_max, penetration beyond depth_max,
tracking beyond the path tolerance, and in hybrid mode contact lost for longer than lost_max
after it was made (a position-mode task may leave the surface).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.jit import inner, kernel

from .articulated import aba
from .contact_laws import hybrid_torque, impedance_torque, tip_jacobian6, tip_state
from .control_loop import servo_acceleration
from .dynamics import rk4_of, rnea
from .loop_status import (
    F_CONTACT_LOST,
    F_DEPTH,
    F_FORCE,
    RUNNING,
    command_status,
    steps_of,
)
from .surfaces import field_depth

# the control laws of the contact loop
POSITION, HYBRID, IMPEDANCE = 0, 1, 2


@inner
def contact_force(tip, v, geo, H, env):
    """(force on the tool (3,), penetration) at tip position and velocity (base frame) from
    the height field (geo, H) (:func:`roboturb_sim.surfaces.field_depth`) and env = [k, d, mu,
    v_slip].
    """
    depth, nrm = field_depth(geo, H, tip)
    F = np.zeros(3)
    if depth <= 0.0:
        return F, depth
    vn = nrm[0] * v[0] + nrm[1] * v[1] + nrm[2] * v[2]
    fn = env[0] * depth - env[1] * vn
    if fn < 0.0:
        fn = 0.0
    vt = v - vn * nrm
    speed = np.sqrt(vt[0] ** 2 + vt[1] ** 2 + vt[2] ** 2)
    scale = env[2] * fn / np.sqrt(speed * speed + env[3] * env[3])
    for i in range(3):
        F[i] = fn * nrm[i] - scale * vt[i]
    return F, depth


@inner
def _in_contact(ctx, t, q, qd):
    """The plant's acceleration under the held torque and the contact force at (q, qd), and
    that force: ctx = (plant, u, L) (L: the loop call, :class:`structs.Loop`: the tool, the
    surface, L.Jp scratch); an ``accel`` of :func:`roboturb_sim.dynamics.rk4_of`.
    """
    P, u, L = ctx
    J6 = L.Jp
    tip, _ = tip_jacobian6(P, q, L.tool, J6)
    J = J6[:3]
    F, _ = contact_force(tip, J @ qd, L.field, L.H, L.env)
    return aba(P, q, qd, u + J.T @ F), F


_rk4_in_contact = rk4_of(_in_contact)


@kernel(nogil=True)
def sense_contact(P, q, qd, tool, geo, H, env, Jp, noise, bias):
    """The true contact now: (the wrist sensor's force on the tool (3,) with its noise and bias
    (3,), last-link frame), penetration, the true force against the torch axis, the sensor's
    reading of it).
    """
    tip, R = tip_state(P, q, tool, Jp)
    axis = R @ tool[3:6]
    Ft, depth = contact_force(tip, Jp[:3] @ qd, geo, H, env)
    fn_true = -(axis[0] * Ft[0] + axis[1] * Ft[1] + axis[2] * Ft[2])   # pushes the torch back
    Fm = Ft + R @ bias
    if noise > 0.0:
        for i in range(3):
            Fm[i] += np.random.normal(0.0, noise)
    f_meas = -(axis[0] * Fm[0] + axis[1] * Fm[1] + axis[2] * Fm[2])
    return Fm, depth, fn_true, f_meas


@inner
def _contact_fault(t, depth, fn_true, hybrid, force, state):
    """F_FORCE, F_DEPTH or (hybrid only) F_CONTACT_LOST, else RUNNING; updates the contact
    bookkeeping in state (contact_seen, lost_since).
    """
    if depth > 0.0:
        state[1] = 1.0
        state[2] = -1.0
    elif hybrid and state[1] > 0.0:              # a contact task lost its contact
        if state[2] < 0.0:
            state[2] = t
        elif t - state[2] > force[5]:
            return F_CONTACT_LOST
    if fn_true > force[3]:
        return F_FORCE
    if depth > force[4]:
        return F_DEPTH
    return RUNNING


@njit(cache=True, inline='always')
def _contact_step(L, plant, ctrl, t, q, qd, dt):
    """One control step in contact (a ``step`` of :func:`loop_status.steps_of`); the contact's
    faults, then the command's effort and tracking, checked before the plant integrates it.
    """
    tool, force, out_state = L.tool, L.force, L.cstate
    qr, vr, ar, qm, J6 = L.qr, L.vr, L.ar, L.qm, L.J6
    hybrid = L.mode == HYBRID
    v, done = servo_acceleration(L, t, q, qd)
    F_meas, depth, fn_true, f_meas = sense_contact(plant, q, qd, tool, L.field, L.H, L.env,
                                                   L.Jp, force[6], force[7:10])
    status = _contact_fault(t, depth, fn_true, hybrid, force, out_state)
    if status != RUNNING:
        return status, q, qd, done
    out_state[3], out_state[4] = depth, f_meas
    if hybrid:
        u = hybrid_torque(ctrl, qm, qd, v, tool, (F_meas, f_meas), force, out_state, dt, J6)
    elif L.mode == IMPEDANCE:
        u = impedance_torque(ctrl, qm, qd, (qr, vr, ar), v, tool, F_meas, L.imp, (J6, L.Jr))
    else:
        u = rnea(ctrl, qm, qd, v)
    status = command_status(qr, qm, u, L.tol, L.emax, L.err, L.u)
    if status != RUNNING:
        return status, q, qd, done
    qn, vn, F1 = _rk4_in_contact((plant, u, L), t, q, qd, dt)
    out_F = L.F
    for k in range(out_F.shape[0]):
        out_F[k] = F1[k]
    return RUNNING, qn, vn, done


_contact_steps = steps_of(_contact_step)


@kernel(nogil=True)
def run_contact_steps(clock, state, L, plant, ctrl, watch):
    """Advance clock = (steps, dt, t) control steps in contact (state = (q, qd), changed in
    place).

    L: the call (:func:`loop_status.new_loop`): the reference, the law L.mode (POSITION,
    HYBRID or IMPEDANCE) and its gains kp, kd, counts, the limits; written: the last torques
    L.u, the largest |e| L.err, the last force on the tool L.F (3,), L.cstate = [integral,
    contact_seen (0/1), lost_since, depth, measured normal force] carried between calls; the
    contact: L.tool = [tip (3), torch axis (3)] in the last link, (L.field, L.H) the surface,
    L.env = [k, d, mu, v_slip], L.force = [f_d, k_fi, d_n, f_max, depth_max, lost_max,
    sensor_noise, sensor bias in the last link (3)], L.imp = [M_d, D_d, K_d] diagonals (18,).
    plant, ctrl: the plant's and the controller's models (:class:`structs.Arm`); watch: the
    protective stop's watched points and walls (:func:`loop_status.guard_status`). Returns
    (status, steps done, time).
    """
    return _contact_steps(clock, state, L, plant, ctrl, watch)
