"""The Roboturb solver's layer runs in compiled code (numba): free-mode stretches, smooth
activation's look-ahead, and stretches with walls, each in one call; every point's step is
:func:`decision_kernel.advance` (Fig. 7.7, seed 001 §7.1, §7.3) over the network step of
:mod:`network_kernel`.

A layer's constants travel as :class:`Solver` (the robot, the step, the walls) and its
per-point arrays as :class:`structs.Records` (and a :class:`structs.Snap` per point: the
state before it, smooth activation's rewind targets).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from roboturb_description.jit import inner, kernel

from . import decision_kernel as dk
from . import decision_state as ds
from .collision_kernel import distances
from .network_kernel import OK, _runtime_false, integrate_ws, workspace
from .structs import Records, Walls

# The solver: the serial robot (network_kernel.Robot), how a point's step is made
# (network_kernel.Step), the watched points and walls (structs.Walls, made by new_walls).
Solver = namedtuple('Solver', 'robot step walls')
# Smooth activation's schedule: on or off, the held distance d + W per point (N, P, W; -inf
# none), the first point it does not cover, the free distances known (N, P, W).
Schedule = namedtuple('Schedule', 'smooth target to d_free')


@kernel
def new_walls(points, walls, root, tree, distmin):
    """:class:`structs.Walls` (its docstring gives the fields) of the watched points (body,
    xyz, xyz_b, slides, radius), the walls (kind, normals, offsets, centres: scene.wall_arrays),
    the meshes' roots and tree, and Distmin (m).
    """
    body, xyz, xyz_b, slides, radius = points
    kind, normals, offsets, centres = walls
    return Walls(body, xyz, xyz_b, slides, radius, kind, normals, offsets, centres, root, tree,
                 distmin)


@kernel
def new_records(arrays):
    """The :class:`structs.Records` of a layer's record arrays, a tuple in its fields' order
    (its docstring gives them).
    """
    q, cp, cr, it, mode, Ns, D, d, pair, dfree, qfree, pair2, Ns2 = arrays
    return Records(q, cp, cr, it, mode, Ns, D, d, pair, dfree, qfree, pair2, Ns2)


@inner
def _free_point(goal, state, solver, net, ws, dq, saved, evaluated):
    """One free-mode point (walls ignored): the step of :func:`decision_kernel.free_step`,
    then Algorithm 2; where it does not converge, the state (q, B, Ns) is
    put back from ``saved``'s copy. Returns integrate's (status, iterations, closure errors).
    """
    q, B, Ns = state
    sq, sB, sNs = saved
    ds.copy_qbn(q, B, Ns, sq, sB, sNs)
    dk.free_step(goal, q, net, solver.step, dq)
    status, it, pos, rot = integrate_ws(q, dq, solver.robot, net, solver.step, Ns, B, ws,
                                        evaluated)
    if status != OK:
        ds.copy_qbn(sq, sB, sNs, q, B, Ns)
    return status, it, pos, rot


@kernel
def free_run(state, goals, i0, solver, net, rec):
    """Free-mode points i0, i0 + 1, ... of a path in one call (no walls).

    Each point: the trajectory chain's step to goals[i] (its six joint values; angle steps
    wrapped to [-pi, pi)), the carriage's p_y step = the tool's step along long_dir plus
    rail_return times the rail's gap to its offset (eq. 7.1), then Algorithm 2 (integrate).
    The state (q, B, Ns) and the records (:class:`structs.Records`: joints, closure errors,
    iterations, N_s) are written in place. Stops before the first point whose step does not
    converge, with the state as it was before that point (:func:`wall_run` makes it, in
    sub-steps): returns (that point or N, its status).
    """
    q, B, Ns = state
    ws = workspace(q.shape[0], net.sec.shape[0])
    saved = (np.empty_like(q), np.empty_like(B), np.empty_like(Ns))
    dq = np.empty(7)
    for i in range(i0, goals.shape[0]):
        status, it, pos, rot = _free_point(goals[i], state, solver, net, ws, dq, saved, i > i0)
        if status != OK:
            return i, status
        _record_step(i, q, Ns, (pos, rot, it), rec)
    return goals.shape[0], OK


@inner
def _record_step(i, q, Ns, errors, rec):
    """Point i's joints, closure errors and iterations (errors = (pos, rot, it)) and N_s."""
    for k in range(7):
        rec.q[i, k] = q[k]
    rec.cp[i] = errors[0]
    rec.cr[i] = errors[1]
    rec.it[i] = errors[2]
    for r in range(Ns.shape[0]):
        for c in range(Ns.shape[1]):
            rec.Ns[i, r, c] = Ns[r, c]


LOOKAHEAD_STOPPED, LOOKAHEAD_END, LOOKAHEAD_FAILED = 0, 1, 2


@kernel
def lookahead_run(k0, goals, timing, state, solver, net, out):
    """Smooth activation's look-ahead (RoboturbIK._schedule_episode) from point k0: free-mode
    points, walls ignored, each one's distances (P, W) into d_free[k]; timing = (t (N,) s,
    the activation's acceleration m/s^2, whether point k0's step is made already); out =
    (d_free, track), track = [last point with a push, the cover's reach (s)], in/out. The
    push R = max(Distmin - d) > 0 moves the reach to sqrt(2 R / accel); the run stops at the
    first point without a push more than twice the reach after the last push. Returns (k,
    LOOKAHEAD_STOPPED at k / END (k = N) / FAILED: k's step did not converge, the state as
    before it).
    """
    q, B, Ns = state
    t, accel, made = timing
    d_free, track = out
    walls = solver.walls
    distmin = walls.distmin
    ws = workspace(q.shape[0], net.sec.shape[0])
    saved = (np.empty_like(q), np.empty_like(B), np.empty_like(Ns))
    dq = np.empty(7)
    D = np.empty((walls.body.shape[0], walls.offsets.shape[0]))
    at_q = _runtime_false(q)            # ws holds the network at q
    for k in range(k0, goals.shape[0]):
        if not (made and k == k0):
            status, _, _, _ = _free_point(goals[k], state, solver, net, ws, dq, saved, at_q)
            if status != OK:
                return k, LOOKAHEAD_FAILED
            at_q = True
        distances(B, walls, D)
        push = -np.inf
        for p in range(D.shape[0]):
            for w in range(D.shape[1]):
                d_free[k, p, w] = D[p, w]
                push = max(push, distmin - D[p, w])
        if push > 0:
            track[0] = k
            track[1] = max(track[1], math.sqrt(2.0 * push / accel))
        elif t[k] - t[int(track[0])] > 2.0 * track[1]:
            return k, LOOKAHEAD_STOPPED
    return goals.shape[0], LOOKAHEAD_END


@inner
def _record_point(i, mode, work, state, errors, schedule, rec):
    """Point i's records, as RoboturbIK.solve keeps them: the free trial (work.trial: tq, tB,
    tNs, Df) if it stands; the state after the step and its distances work.D (P, W); errors =
    (pos, rot, it); into rec (:class:`structs.Records`); free points after the schedule's end give
    d_free; two held pairs, the second; three circuits (two pairs, the roll), their N_s.
    """
    D, have_free = work.D, work.flags[ds.HAVE_FREE] == 1
    P, W = D.shape
    ints = mode.ints
    kind, hp, hw = ints[ds.KIND], ints[ds.PAIR_P], ints[ds.PAIR_W]
    tq, Df = work.trial[0], work.trial[3]
    if have_free:
        for k in range(7):
            rec.qfree[i, k] = tq[k]
    d0 = np.inf
    for p in range(P):
        for w in range(W):
            rec.D[i, p, w] = D[p, w]
    for w in range(W):
        d0 = min(d0, D[0, w])
    if W > 0:
        rec.d[i] = d0
    if kind != ds.FREE:
        rec.pair[i, 0] = hp
        rec.pair[i, 1] = hw
        if have_free:
            rec.dfree[i] = Df[hp, hw]
    elif schedule.smooth and i >= schedule.to:
        for p in range(P):
            for w in range(W):
                schedule.d_free[i, p, w] = D[p, w]
    two = kind == ds.TWO_PAIRS_HELD
    rec.pair2[i, 0] = ints[ds.PAIR2_P] if two else -1
    rec.pair2[i, 1] = ints[ds.PAIR2_W] if two else -1
    if kind >= ds.TWO_PAIRS_HELD and i < rec.Ns2.shape[0]:
        Ns2 = work.Ns2                           # three circuits: two pairs, or the roll
        for r in range(Ns2.shape[0]):
            for c in range(Ns2.shape[1]):
                rec.Ns2[i, r, c] = Ns2[r, c]
    rec.mode[i] = kind
    _record_step(i, state[0], state[2], errors, rec)


@kernel(nogil=True)
def wall_run(i0, goals, state, mode, solver, nets, schedule, out):
    """Points i0, i0 + 1, ... of a path with walls in one call, each decided by
    :func:`decision_kernel.advance` (Fig. 7.7). Stops, the state and the mode as before it, at
    the first point that needs smooth activation's look-ahead or fails: returns (that point
    or N, DONE / LOOKAHEAD / the fault code in the log).

    state = (q, B, Ns), in/out; mode: :class:`decision_state.Mode`, in/out; nets = (free,
    collision, two pairs, the roll's hold) (:class:`Net`; the collision chain in the second's
    slot 1, in/out; the last two have three circuits where the torch's roll is a second
    redundant degree, else they are the second); out =
    (:class:`structs.Records`, hist: the :class:`structs.Snap` before each point, the
    :class:`decision_state.Log` of switches and faults).
    """
    rec, hist, log = out
    walls = solver.walls
    work = ds.new_work(state, nets, walls.body.shape[0], walls.offsets.shape[0])
    for i in range(i0, goals.shape[0]):
        ds.save(hist, i, state, mode, nets[1])
        events = log.count[0]
        code, it, pos, rot = dk.advance(i, goals[i], state, mode, solver, nets, schedule, work,
                                        log)
        if code != ds.DONE:
            ds.restore(hist, i, state, mode, nets[1])
            log.count[0] = events
            return i, code
        if work.flags[ds.D_AT_STATE] == 0:
            distances(state[1], walls, work.D)
        _record_point(i, mode, work, state, (pos, rot, it), schedule, rec)
    return goals.shape[0], ds.DONE
