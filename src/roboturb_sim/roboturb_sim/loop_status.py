"""Status codes of the driver's compiled loops (position and contact), what they mean, the
checks both loops make every control step, and the loop itself (:func:`steps_of`): one
protocol of a control step for both.
"""

import numpy as np
from numba import njit

from roboturb_description.jit import kernel
from roboturb_description.kernels import link_frames_into

from .guard import min_clearance
from .structs import Loop

RUNNING, DONE, F_POSITION, F_VELOCITY, F_EFFORT, F_TRACKING = 0, 1, 2, 3, 4, 5
F_FORCE, F_DEPTH, F_CONTACT_LOST, F_GUARD = 6, 7, 8, 9
FAULT_TEXT = {F_POSITION: 'position limit', F_VELOCITY: 'velocity limit',
              F_EFFORT: 'effort limit', F_TRACKING: 'path tolerance (tracking error)',
              F_FORCE: 'contact force above max_force',
              F_DEPTH: 'tool driven into the surface beyond max_depth',
              F_CONTACT_LOST: 'contact lost for longer than contact_lost_time',
              F_GUARD: 'protective stop (a monitored point inside guard_margin of a wall)'}


@njit(cache=True, inline='always')
def command_status(qr, qm, u, tol, emax, out_err, out_u):
    """Tracking error and effort of one control step (records the largest |e| and u)."""
    for j in range(qr.shape[0]):
        e = abs(qr[j] - qm[j])
        if e > out_err[j]:
            out_err[j] = e
        if e > tol[j]:
            return F_TRACKING
        out_u[j] = u[j]
        if abs(u[j]) > emax[j]:
            return F_EFFORT
    return RUNNING


@njit(cache=True, inline='always')
def commit_state(q, qd, qn, vn, lower, upper, vmax):
    """Take the step's new state (q, qd written in place) if it is within the position and
    velocity limits; otherwise keep the state before the step (the limits are never crossed:
    the brakes then hold the arm there) and return the fault.
    """
    for j in range(q.shape[0]):
        if qn[j] < lower[j] or qn[j] > upper[j]:
            return F_POSITION
        if abs(vn[j]) > vmax[j]:
            return F_VELOCITY
    for j in range(q.shape[0]):
        q[j] = qn[j]
        qd[j] = vn[j]
    return RUNNING


@njit(cache=True, inline='always')
def guard_status(P, q, moved, watch, L):
    """F_GUARD when a watched point of the arm at q is closer than the margin L.stop[0] to a
    wall (watch: :class:`structs.Watch`; the distance and its pair are written to
    L.stop[1:3] at the stop); RUNNING otherwise or with nothing to watch. L.Rg, L.pg: scratch
    for the link frames.

    ``moved``: how far a watched point may have moved since the last call (sum_j |dq_j|
    reach_j, m): the clearance is computed again only once the points may have used up what
    the last one left above the margin (L.stop[3], m; 0: compute now), since a point's
    distance to a wall changes by at most what the point moves. A stop is never missed: the
    clearance stays above the margin until then.
    """
    stop = L.stop
    if watch.links.shape[0] == 0 or watch.normals.shape[0] == 0:
        return RUNNING
    stop[3] -= moved
    if stop[3] > 0.0:
        return RUNNING
    R, p = L.Rg, L.pg
    link_frames_into(P.oR, P.op, P.ax, P.prism, q, R, p)
    d, k = min_clearance(R, p, watch)
    if d < stop[0]:
        stop[1], stop[2] = d, k
        return F_GUARD
    stop[3] = d - stop[0]
    return RUNNING


@njit(cache=True, inline='always')
def step_status(L, q, qd, qn, vn, P, watch, clock):
    """The end of control step s: the new state (qn, vn) taken into (q, qd) if within the
    limits (L.lower, L.upper, L.vmax; :func:`commit_state`), then the protective stop at it
    (:func:`guard_status`, with the bound of the step's motion); clock = (s, t, dt). Returns
    (status, the steps made, the time): (.., s + 1, t + dt) when the step was taken, (.., s, t)
    when it was not.
    """
    s, t, dt = clock
    reach = L.reach
    moved = np.inf                   # no bound: the clearance computed at every step
    if reach.shape[0] == q.shape[0]:
        moved = 0.0
        for j in range(q.shape[0]):
            moved += abs(qn[j] - q[j]) * reach[j]
    status = commit_state(q, qd, qn, vn, L.lower, L.upper, L.vmax)
    if status != RUNNING:
        return status, s, t
    return guard_status(P, q, moved, watch, L), s + 1, t + dt


def steps_of(step):
    """The driver's loop of control steps around one step's control and integration:
    ``step(L, plant, ctrl, t, q, qd, dt)`` returns (status of the command, q, qd after dt,
    whether the reference has ended), the plant not yet moved (a status other than RUNNING
    stops the loop before it moves). Returns the compiled ``run(clock, state, L, plant, ctrl,
    watch)``: clock = (steps, dt, t) from simulated time t, state = (q, qd) changed in place,
    L the call's :class:`structs.Loop`, plant and ctrl the plant's and the controller's
    :class:`structs.Arm`, watch the guard's :class:`structs.Watch`; each step's new state
    taken within the limits and the protective stop checked after it (:func:`step_status`);
    (status, steps done, time).

    A factory, as :func:`roboturb_sim.dynamics.rk4_of` (a closure over ``step`` is cached).
    """
    @njit(cache=True, inline='always')
    def run(clock, state, L, plant, ctrl, watch):
        steps, dt, t = clock
        q, qd = state
        L.stop[3] = 0.0                    # the clearance computed at the first step
        reached = False
        for s in range(steps):
            status, qn, vn, done = step(L, plant, ctrl, t, q, qd, dt)
            if status != RUNNING:
                return status, s, t
            status, made, t = step_status(L, q, qd, qn, vn, plant, watch, (s, t, dt))
            if status != RUNNING:
                return status, made, t
            reached = reached or done
        return (DONE if reached else RUNNING), steps, t
    return run


@kernel
def _loop(plan, mode, continuous, arrays):
    times, coeffs, final = plan
    (kp, kd, M0, counts, lower, upper, vmax, emax, tol, u, err, F, cstate, tool, field, H, env,
     force, imp, stop, reach) = arrays
    n = kp.shape[0]
    return Loop(times, coeffs, final, mode, continuous, kp, kd, M0, counts, lower, upper, vmax,
                emax, tol, u, err, F, cstate, tool, field, H, env, force, imp, stop, reach,
                np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty((6, n)),
                np.empty((6, n)), np.empty((6, n)), np.empty((n, 3, 3)), np.empty((n, 3)))


_NO_FIELD = (np.zeros(16), np.zeros((2, 2)))


def new_loop(plan, mode: int, continuous: bool, law, limits, out, contact, guard) -> Loop:
    """The :class:`structs.Loop` of one call of a control loop, on these arrays (the loop
    writes out's and guard's in place): plan = (times, coeffs, final); law = (kp, kd, M0,
    counts); limits = (lower, upper, vmax, emax, tol); out = (u, err, F, cstate); contact =
    (tool, field, H, env, force, imp) (None: free space); guard = (stop, reach); the scratch
    is made here.
    """
    for name, a in zip(('u', 'err', 'F', 'cstate', 'stop'), (*out, guard[0])):
        if a.dtype != np.float64 or not a.flags.c_contiguous:
            raise ValueError(f'a control loop writes its outputs in place: {name} must be a '
                             f'C-contiguous float64 array, not {a.dtype} with strides '
                             f'{a.strides}')
    if contact is None:
        contact = (np.zeros(6), *_NO_FIELD, np.zeros(4), np.zeros(10), np.zeros(18))
    given = (*law, *limits, *out, *contact, *guard)
    return _loop(tuple(np.ascontiguousarray(a, dtype=np.float64) for a in plan), int(mode),
                 int(bool(continuous)),
                 tuple(np.ascontiguousarray(a, dtype=np.float64) for a in given))
