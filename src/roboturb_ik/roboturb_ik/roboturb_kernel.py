"""The Roboturb solver's layer runs in compiled code (numba): free-mode stretches, smooth
activation's look-ahead, and stretches with walls decided point by point as Fig. 7.7 (seed 001,
§7.1, §7.3), each in one call over the network step of :mod:`network_kernel`.

A layer's constants travel as :class:`Solver` (the robot, the step, the walls) and its
per-point arrays as :class:`Records`, :class:`History` and :class:`Trials`.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from roboturb_description.kernels import rxyz_angles_into

from .network_kernel import OK, _runtime_false, integrate_ws, point_wall_distances, workspace

# The monitored points (body indices (P,), offsets (P, 3)), the walls (normals (W, 3), n . point
# (W,)) and Distmin (m).
Walls = namedtuple('Walls', 'body xyz normals offsets distmin')
Solver = namedtuple('Solver', 'robot step walls')
# A solved layer's per-point records (RoboturbIK.solve's), N points.
Records = namedtuple('Records', 'q cp cr it mode Ns D d pair dfree qfree')
# The state before each point (q, B, Ns and the run's counters): smooth activation's rewind.
History = namedtuple('History', 'q B Ns ints floats')
# Each point's free trial of Fig. 7.7: its distances (N, P, W) and whether it converged (N,).
Trials = namedtuple('Trials', 'D ok')
# Smooth activation's schedule: on or off, the held distance d + W per point (N, P, W; -inf
# none), the first point it does not cover, the free distances known (N, P, W).
Schedule = namedtuple('Schedule', 'smooth target to d_free')


@njit(cache=True, inline='always')
def _distances(B, walls, out):
    point_wall_distances(B, walls.body, walls.xyz, walls.normals, walls.offsets, out)


@njit(cache=True)
def _free_point(goal, state, solver, net, ws, dq, saved, evaluated):
    """One free-mode point (RoboturbIK._advance_mode without walls): the step of
    :func:`_free_step`, then Algorithm 2; where it does not converge, the state (q, B, Ns) is
    put back from ``saved``'s copy. Returns integrate's (status, iterations, closure errors).
    """
    q, B, Ns = state
    sq, sB, sNs = saved
    _copy_state(q, B, Ns, sq, sB, sNs)
    _free_step(goal, q, net.T_base, solver.step, dq)
    status, it, pos, rot = integrate_ws(q, dq, solver.robot, net, solver.step, Ns, B, ws,
                                        evaluated)
    if status != OK:
        _copy_state(sq, sB, sNs, q, B, Ns)
    return status, it, pos, rot


@njit(cache=True)
def free_run(state, goals, i0, solver, net, rec):
    """Free-mode points i0, i0 + 1, ... of a path in one call (Fig. 7.7 out of collision).

    Each point: the trajectory chain's step to goals[i] (its six joint values; angle steps
    wrapped to [-pi, pi)), the carriage's p_y step = the tool's step along long_dir plus
    rail_return times the rail's gap to its offset (eq. 7.1), then Algorithm 2 (integrate).
    The state (q, B, Ns) and the records (:class:`Records`: joints, closure errors,
    iterations, N_s) are written in place. Stops before the first point whose step does not
    converge, with the state as it was before that point: returns (that point or N, its
    status).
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


@njit(cache=True, inline='always')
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


@njit(cache=True)
def lookahead_run(k0, goals, t, state, solver, net, accel, out):
    """Smooth activation's look-ahead (RoboturbIK._schedule_episode) from point k0: free-mode
    points, walls ignored, each one's distances (P, W) into d_free[k]; out = (d_free, track),
    track = [last point with a push, the cover's reach (s)], in/out. The push R =
    max(Distmin - d) > 0 moves the reach to sqrt(2 R / accel); the run stops at the first point
    without a push more than twice the reach after the last push. Returns (k, LOOKAHEAD_STOPPED
    at k / END (k = N) / FAILED: k's step did not converge, the state as before it).
    """
    q, B, Ns = state
    d_free, track = out
    walls = solver.walls
    distmin = walls.distmin
    ws = workspace(q.shape[0], net.sec.shape[0])
    saved = (np.empty_like(q), np.empty_like(B), np.empty_like(Ns))
    dq = np.empty(7)
    D = np.empty((walls.body.shape[0], walls.offsets.shape[0]))
    for k in range(k0, goals.shape[0]):
        status, _, _, _ = _free_point(goals[k], state, solver, net, ws, dq, saved, k > k0)
        if status != OK:
            return k, LOOKAHEAD_FAILED
        _distances(B, walls, D)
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


HANDBACK = -1   # wall_run: this point goes point by point (a switch, an error or a refinement)


@njit(cache=True, inline='always')
def _copy_state(q, B, Ns, q_to, B_to, Ns_to):
    for k in range(q.shape[0]):
        q_to[k] = q[k]
    for b in range(B.shape[0]):
        for r in range(4):
            for c in range(4):
                B_to[b, r, c] = B[b, r, c]
    for r in range(Ns.shape[0]):
        for c in range(Ns.shape[1]):
            Ns_to[r, c] = Ns[r, c]


@njit(cache=True, inline='always')
def _free_step(goal, q, T_base, step, dq):
    """Into dq (7,): the trajectory chain's step to ``goal`` (angles wrapped to [-pi, pi)) and the
    carriage's p_y step (the tool's step along long_dir plus the rail's return, eq. 7.1);
    T_base[0]: the trajectory chain's base.
    """
    long_dir = step.long_dir
    for k in range(6):
        d = goal[k] - q[7 + k]
        dq[k] = (d + math.pi) % (2.0 * math.pi) - math.pi if k >= 3 else d
    step_long = 0.0
    tool_long = 0.0
    for r in range(3):
        dp = T_base[0, r, 0] * dq[0] + T_base[0, r, 1] * dq[1] + T_base[0, r, 2] * dq[2]
        p = T_base[0, r, 0] * q[7] + T_base[0, r, 1] * q[8] + T_base[0, r, 2] * q[9]
        step_long += long_dir[r] * dp
        tool_long += long_dir[r] * p
    dq[6] = step_long + step.rail_return * (tool_long - step.rail_offset - q[0])


@njit(cache=True)
def _allowed_at(i, schedule, distmin, allowed):
    """Fill allowed (P, W) with each pair's distance to keep at point i (Distmin, or smooth
    activation's schedule where higher); whether any pair's is above Distmin.
    """
    P, W = allowed.shape
    smooth, target = schedule.smooth, schedule.target
    any_above = False
    for p in range(P):
        for w in range(W):
            a = distmin
            if smooth and target[i, p, w] > distmin:
                a = target[i, p, w]
            allowed[p, w] = a
            any_above = any_above or a > distmin
    return any_above


@njit(cache=True)
def _hold_choice(i, have_free, Df, dmin, distmin, schedule, any_above):
    """The pair RoboturbIK._pair_to_hold picks after a free trial with distances Df (P, W)
    (-1, -1: none; the deepest pair inside Distmin, else with smooth activation the pair whose
    schedule at point i is farthest above Df); any_above: :func:`_allowed_at`'s.
    """
    P, W = Df.shape
    target = schedule.target
    hp, hw = -1, -1
    if have_free and dmin < distmin:
        best = np.inf
        for p in range(P):
            for w in range(W):
                if Df[p, w] < best:
                    best, hp, hw = Df[p, w], p, w
    elif have_free and schedule.smooth and any_above:
        best = -np.inf
        hp, hw = 0, 0
        for p in range(P):
            for w in range(W):
                v = target[i, p, w] - Df[p, w] if math.isfinite(target[i, p, w]) else -np.inf
                if v > best:
                    best, hp, hw = v, p, w
    return hp, hw


@njit(cache=True)
def _others_clear(B, walls, pair, with_held, D):
    """Whether every (point, wall) pair is at Distmin - 1e-9 or more at body poses B (the held
    pair too when ``with_held``); the distances in D.
    """
    _distances(B, walls, D)
    for p in range(D.shape[0]):
        for w in range(D.shape[1]):
            held = p == pair[0] and w == pair[1]
            if (with_held or not held) and D[p, w] < walls.distmin - 1e-9:
                return False
    return True


@njit(cache=True, inline='always')
def _record_trial(i, tq, Df, rec_qfree, trial_D):
    """A converged trial's joints and distances into point i's records."""
    for k in range(7):
        rec_qfree[i, k] = tq[k]
    for p in range(Df.shape[0]):
        for w in range(Df.shape[1]):
            trial_D[i, p, w] = Df[p, w]


@njit(cache=True)
def _record_point(i, mode, have_free, trial, state, D, errors, schedule, rec, trials):
    """Point i's records, as RoboturbIK.solve keeps them: mode = (kind, pair); the free trial
    (tq, tB, tNs, Df) and whether it converged; the state after the step and its distances D;
    errors = (pos, rot, it); into rec (:class:`Records`) and trials (:class:`Trials`).
    """
    P, W = D.shape
    kind, pair = mode
    tq, Df = trial[0], trial[3]
    trials.ok[i] = have_free
    if have_free:
        _record_trial(i, tq, Df, rec.qfree, trials.D)
    d0 = np.inf
    for p in range(P):
        for w in range(W):
            rec.D[i, p, w] = D[p, w]
    for w in range(W):
        d0 = min(d0, D[0, w])
    rec.d[i] = d0
    if kind == 1:
        rec.pair[i, 0] = pair[0]
        rec.pair[i, 1] = pair[1]
        if have_free:
            rec.dfree[i] = Df[pair[0], pair[1]]
    elif schedule.smooth and i >= schedule.to:
        for p in range(P):
            for w in range(W):
                schedule.d_free[i, p, w] = D[p, w]
    rec.mode[i] = kind
    _record_step(i, state[0], state[2], errors, rec)


@njit(cache=True)
def _skip_rule(Df, pair, distmin, ints, floats):
    """The abrupt switch's skipped free trials: after a trial that left the held pair at d,
    skip as many points (at most 4) as, at the rate d changed, it cannot be out yet.
    """
    d = Df[pair[0], pair[1]]
    if math.isfinite(floats[0]):
        rate = abs(d - floats[0])
        ints[0] = int(min(4.0, 0.5 * (distmin - d) / max(rate, 1e-12)))
    floats[0] = d


@njit(cache=True)
def _save_point(i, state, ints, floats, hist):
    """The state (q, B, Ns, ints, floats) into the history of point i."""
    q, B, Ns = state
    _copy_state(q, B, Ns, hist.q[i], hist.B[i], hist.Ns[i])
    hist.ints[i, 0] = ints[0]
    for k in range(floats.shape[0]):
        hist.floats[i, k] = floats[k]


@njit(cache=True)
def _restore_point(i, state, ints, floats, hist):
    """The state (q, B, Ns, ints, floats) back from the history of point i."""
    q, B, Ns = state
    _copy_state(hist.q[i], hist.B[i], hist.Ns[i], q, B, Ns)
    ints[0] = hist.ints[i, 0]
    for k in range(floats.shape[0]):
        floats[k] = hist.floats[i, k]


@njit(cache=True)
def _free_trial(state, kind, trial, dq, solver, net_f, ws, at_q):
    """Fig. 7.7's free-mode trial of the step dq from the state (q, B) into trial (tq, tB,
    tNs); in collision mode the carriage chain is first closed on the carriage (a translation
    along the rail). Returns integrate's (status, iterations, closure errors).
    """
    q, B = state[0], state[1]
    tq, tB, tNs = trial[0], trial[1], trial[2]
    carriage = net_f.end[1]
    for k in range(q.shape[0]):
        tq[k] = q[k]
    if kind == 1:
        for k in range(3):
            tq[13 + k] = B[carriage, k, 3]
        rxyz_angles_into(B[carriage], tq, 16)
    return integrate_ws(tq, dq, solver.robot, net_f, solver.step, tNs, tB, ws, at_q)


@njit(cache=True)
def _held_step(i, state, dq, floats, solver, net_c, ws, at_q, hist):
    """Point i's collision-mode step (RoboturbIK._hold): the trajectory chain's dq[:6] with the
    held distance p_z driven to floats[1]; where that target above Distmin is out of reach,
    Distmin (floats[1] then says so), from the state before the point again (hist).
    Returns integrate's (status, iterations, errors).
    """
    q, B, Ns = state
    distmin = solver.walls.distmin
    dq[6] = floats[1] - q[15]
    status, it, pos, rot = integrate_ws(q, dq, solver.robot, net_c, solver.step, Ns, B, ws,
                                        at_q)
    if status != OK and floats[1] > distmin:
        _copy_state(hist.q[i], hist.B[i], hist.Ns[i], q, B, Ns)   # rare: views will do
        floats[1] = distmin
        dq[6] = floats[1] - q[15]
        status, it, pos, rot = integrate_ws(q, dq, solver.robot, net_c, solver.step, Ns, B, ws,
                                            _runtime_false(q))
    return status, it, pos, rot


@njit(cache=True)
def _made_trial(state, kind, trial, dq, solver, net_f, ws, at_q):
    """:func:`_free_trial`, and the trial's least distance (its distances in trial's Df; inf:
    it did not converge): integrate's (status, iterations, closure errors) and that distance.
    """
    status, it, pos, rot = _free_trial(state, kind, trial, dq, solver, net_f, ws, at_q)
    if status != OK:
        return status, it, pos, rot, np.inf
    Df = trial[3]
    _distances(trial[1], solver.walls, Df)
    return status, it, pos, rot, Df.min()


@njit(cache=True, nogil=True)
def wall_run(i0, goals, state, mode, solver, nets, schedule, out):
    """Points i0, i0 + 1, ... of a path with walls in one call, decided as
    RoboturbIK._advance_mode does (Fig. 7.7) while the mode stays: free steps kept where every
    (point, wall) pair stays at Distmin (and no schedule holds one), or the held pair held at
    its target while every other pair stays at Distmin. Stops, the state as before it, at the
    first point it cannot decide alone (a switch, a look-ahead, a step that does not converge,
    another pair inside): returns (that point or N, HANDBACK or OK).

    state = (q, B, Ns), in/out; mode = (kind, pair (2,), ints, floats): ints, floats =
    [skip_free], [last_d_free (NaN: none), target], in/out; nets = (free, collision)
    (:class:`Net`); out = (:class:`Records`, :class:`History`: the state before each point,
    :class:`Trials`: each point's free trial).
    """
    q, B, Ns = state
    kind, pair, ints, floats = mode
    net_f, net_c = nets
    rec, hist, trials = out
    walls = solver.walls
    distmin = walls.distmin
    m, PW = q.shape[0], (walls.body.shape[0], walls.offsets.shape[0])
    # the free trials', the held steps'
    ws, ws_h = workspace(m, net_f.sec.shape[0]), workspace(m, net_c.sec.shape[0])
    # ws / ws_h at the state q (after a kept free / held step)
    trial_at_q = held_at_q = _runtime_false(q)
    tq, tB, tNs, dq = np.empty(m), np.empty_like(B), np.empty_like(Ns), np.empty(7)
    Df, D, allowed = np.empty(PW), np.empty(PW), np.empty(PW)
    trial = (tq, tB, tNs, Df)
    for i in range(i0, goals.shape[0]):
        _save_point(i, state, ints, floats, hist)
        _free_step(goals[i], q, net_f.T_base, solver.step, dq)
        any_above = _allowed_at(i, schedule, distmin, allowed)
        skipping = _skipping(kind, schedule.smooth, ints)
        status, it, pos, rot, dmin = -1, 0, 0.0, 0.0, np.inf
        if not skipping:
            status, it, pos, rot, dmin = _made_trial(state, kind, trial, dq, solver, net_f, ws,
                                                     trial_at_q)
        have_free = status == OK
        hp, hw = _hold_choice(i, have_free, Df, dmin, distmin, schedule, any_above)
        if schedule.smooth and hp >= 0 and i >= schedule.to and Df[hp, hw] < distmin:
            return i, HANDBACK                 # a look-ahead
        if have_free and hp < 0:
            if kind != 0:
                return i, HANDBACK             # back to free mode: a switch
            _copy_state(tq, tB, tNs, q, B, Ns)
            floats[0] = np.nan
            trial_at_q = True
            _distances(B, walls, D)
        else:
            if kind == 0:
                return i, HANDBACK             # activation, or an error
            if skipping:
                ints[0] -= 1
            if have_free and not schedule.smooth:
                _skip_rule(Df, pair, distmin, ints, floats)
            floats[1] = allowed[pair[0], pair[1]]
            status, it, pos, rot = _held_step(i, state, dq, floats, solver, net_c, ws_h,
                                              held_at_q, hist)
            held_at_q = status == OK
            in_band = have_free and schedule.smooth and dmin >= distmin
            if not (held_at_q and _others_clear(B, walls, pair, in_band, D)):
                _restore_point(i, state, ints, floats, hist)
                return i, HANDBACK             # another pair, or no solution
        _record_point(i, (kind, pair), have_free, trial, state, D, (pos, rot, it), schedule,
                      rec, trials)
    return goals.shape[0], OK


@njit(cache=True, inline='always')
def _skipping(kind, smooth, ints):
    """Whether this point's free trial is skipped (the abrupt switch's rule, _skip_rule)."""
    return kind == 1 and ints[0] > 0 and not smooth
