"""Status codes of the driver's compiled loops (position and contact), what they mean, the
checks both loops make every control step, and the loop itself (:func:`steps_of`): one
protocol of a control step for both.
"""

import numpy as np
from numba import njit

from roboturb_description.kernels import link_frames_into

from .guard import min_clearance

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
def guard_status(P, q, moved, guard, R, p):
    """F_GUARD when a monitored point of the arm at q is closer than the margin to a wall
    (guard = (GuardGeometry.arrays(), state, GuardGeometry.reach): state[0] the margin; the
    distance and its pair are written to state[1:3] at the stop); RUNNING otherwise or with
    nothing to watch. R (n, 3, 3), p (n, 3): scratch for the link frames.

    ``moved``: how far a watched point may have moved since the last call (sum_j |dq_j|
    reach_j, m): the clearance is computed again only once the points may have used up what
    the last one left above the margin (state[3], m; 0: compute now), since a point's distance
    to a wall changes by at most what the point moves. A stop is never missed: the clearance
    stays above the margin until then.
    """
    geo, state, _ = guard
    if geo[0].shape[0] == 0 or geo[6].shape[0] == 0:
        return RUNNING
    state[3] -= moved
    if state[3] > 0.0:
        return RUNNING
    link_frames_into(P[0], P[1], P[2], P[3], q, R, p)
    d, k = min_clearance(R, p, geo)
    if d < state[0]:
        state[1], state[2] = d, k
        return F_GUARD
    state[3] = d - state[0]
    return RUNNING


@njit(cache=True, inline='always')
def step_status(state, new, limits, P, guard, scratch, clock):
    """The end of control step s: the new state new = (qn, vn) taken into state = (q, qd) if
    within the limits (lower, upper, vmax = limits[:3]; :func:`commit_state`), then the
    protective stop at it (:func:`guard_status`, with the bound of the step's motion;
    scratch = (R, p)); clock = (s, t, dt). Returns (status, the steps made, the time):
    (.., s + 1, t + dt) when the step was taken, (.., s, t) when it was not.
    """
    s, t, dt = clock
    q, qd = state
    reach = guard[2]
    moved = np.inf                   # no bound: the clearance computed at every step
    if reach.shape[0] == q.shape[0]:
        moved = 0.0
        for j in range(q.shape[0]):
            moved += abs(new[0][j] - q[j]) * reach[j]
    status = commit_state(q, qd, new[0], new[1], limits[0], limits[1], limits[2])
    if status != RUNNING:
        return status, s, t
    return guard_status(P, q, moved, guard, scratch[0], scratch[1]), s + 1, t + dt

def steps_of(step):
    """The driver's loop of control steps around one step's control and integration:
    ``step(ctx, t, q, qd, dt)`` returns (status of the command, q, qd after dt, whether the
    reference has ended), the plant not yet moved (a status other than RUNNING stops the loop
    before it moves). Returns the compiled ``run(clock, state, ctx, limits, P, guard)``:
    clock = (steps, dt, t) from simulated time t, state = (q, qd) changed in place, each step's
    new state taken within the limits and the protective stop checked after it
    (:func:`step_status`; P the plant's kinematic arrays); (status, steps done, time).

    A factory, as :func:`roboturb_sim.dynamics.rk4_of` (a closure over ``step`` is cached).
    """
    @njit(cache=True, inline='always')
    def run(clock, state, ctx, limits, P, guard):
        steps, dt, t = clock
        q, qd = state
        n = q.shape[0]
        Rg = np.empty((n, 3, 3))
        pg = np.empty((n, 3))
        guard[1][3] = 0.0                  # the clearance computed at the first step
        reached = False
        for s in range(steps):
            status, qn, vn, done = step(ctx, t, q, qd, dt)
            if status != RUNNING:
                return status, s, t
            status, made, t = step_status(state, (qn, vn), limits, P, guard, (Rg, pg),
                                          (s, t, dt))
            if status != RUNNING:
                return status, made, t
            reached = reached or done
        return (DONE if reached else RUNNING), steps, t
    return run
