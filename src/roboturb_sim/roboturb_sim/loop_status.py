"""Status codes of the driver's compiled loops (position and contact), what they mean, and the
checks both loops make every control step.
"""

from numba import njit

RUNNING, DONE, F_POSITION, F_VELOCITY, F_EFFORT, F_TRACKING = 0, 1, 2, 3, 4, 5
F_FORCE, F_DEPTH, F_CONTACT_LOST = 6, 7, 8
FAULT_TEXT = {F_POSITION: 'position limit', F_VELOCITY: 'velocity limit',
              F_EFFORT: 'effort limit', F_TRACKING: 'path tolerance (tracking error)',
              F_FORCE: 'contact force above max_force',
              F_DEPTH: 'tool driven into the surface beyond max_depth',
              F_CONTACT_LOST: 'contact lost for longer than contact_lost_time'}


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
    """Take the step's new state (q, qd written in place) and check the position and
    velocity limits.
    """
    for j in range(q.shape[0]):
        q[j] = qn[j]
        qd[j] = vn[j]
    for j in range(q.shape[0]):
        if q[j] < lower[j] or q[j] > upper[j]:
            return F_POSITION
        if abs(qd[j]) > vmax[j]:
            return F_VELOCITY
    return RUNNING
