"""Fig. 7.7's per-point decision (seed 001, §7.1, §7.3), compiled (numba): the one place the
solver decides, for a point or a sub-step, between the free step and a collision chain.

At each point the free solution is tried first (circuit 2: the carriage chain, eq. 7.1); it
stands where every (monitored point, wall) pair stays at Distmin or more. Otherwise circuit 2
becomes the collision chain of the pair the free step drove deepest (eq. 4.22: its distance
p_z is primary and held at Distmin, or at smooth activation's d + W); where that leaves
another pair inside Distmin, the step is made again holding that one (the arm has one
redundant joint: one pair at a time); where that leaves the first inside Distmin and the torch,
free about an axis off the wrist centre, gives a second redundant degree, circuit 3 holds the
second pair beside the first, and a point the rail's self-motion does not move is held by the
roll (:mod:`two_pairs_kernel`). In collision mode the abrupt switch skips the free trial while
the last one left the point so far inside Distmin that, at the rate it was changing, it cannot
be out yet (at most 4 points). A step whose Algorithm 2 reaches its iteration cap is made again
in 2, 4 and 8 sub-steps. :func:`advance` is the whole decision; the layer runs of
:mod:`roboturb_kernel` call it point by point.

The decision's state (its mode, scratch, snapshots and log) is :mod:`decision_state`.

Inlined (``inline='always'``): the small helpers free mode runs per point, and the stages
called from one place (:func:`advance` into the layer run, :func:`_step` into it,
:func:`_in_band` and :func:`_hold_other` into :func:`_wall_step`): a function numba compiles on
its own is a library that links, optimizes and emits again the code of everything it calls, so
each level over the decision compiled it once more (bench/README.md). The stages called from
several places are compiled once each.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from roboturb_description.jit import inner
from roboturb_description.kernels import rxyz_angles_into

from .collision_kernel import (
    distances,
    follows,
    is_fixed,
    self_motion,
    set_collision,
    wall_normal_at,
)
from .decision_state import (
    BAND_PASSES,
    BAND_TOL,
    BEFORE,
    D_AT_STATE,
    DONE,
    EV_COLLISION,
    EV_FREE,
    EV_OTHER,
    EV_ROLL,
    F_N,
    F_P1,
    F_P2,
    F_STATUS,
    F_SUBSTEPS,
    F_V,
    F_VALUE,
    F_W1,
    F_W2,
    FRAC,
    FREE,
    FREE_FAILED,
    HAVE_FREE,
    HELD_AT_Q,
    HELD_FAILED,
    KIND,
    LAST_D_FREE,
    LOOKAHEAD,
    ONE_PAIR,
    PAIR_P,
    PAIR_W,
    ROLL_HELD,
    SAVED,
    SKIP,
    START,
    TARGET,
    TRIAL_AT_Q,
    TWO_PAIRS,
    UNCONTROLLABLE,
    USE_WALLS,
    copy_qbn,
    event,
    fault,
    restore,
    save,
)
from .network_kernel import CAP, OK, _runtime_false, integrate_ws
from .two_pairs_kernel import both_pairs, hold_three


# --- the steps ---------------------------------------------------------------------------------
@njit(cache=True, inline='always')
def free_step(goal, q, net, step, dq):
    """Into dq (7,): the trajectory chain's step to ``goal`` (angles wrapped to [-pi, pi)) and
    the carriage's p_y step (the tool's step along long_dir plus the rail's return, eq. 7.1);
    net.T_base[0]: the trajectory chain's base.

    A trajectory joint that is passive (the torch roll with ``torch_axis_free``) has given its
    primary slot k to a robot joint (net.prim[k] != 7 + k), which is held still: dq[k] = 0.
    """
    long_dir, T_base, prim = step.long_dir, net.T_base, net.prim
    for k in range(6):
        d = goal[k] - q[7 + k]
        if prim[k] != 7 + k:
            dq[k] = 0.0
        else:
            dq[k] = (d + math.pi) % (2.0 * math.pi) - math.pi if k >= 3 else d
    step_long = 0.0
    tool_long = 0.0
    for r in range(3):
        dp = T_base[0, r, 0] * dq[0] + T_base[0, r, 1] * dq[1] + T_base[0, r, 2] * dq[2]
        p = T_base[0, r, 0] * q[7] + T_base[0, r, 1] * q[8] + T_base[0, r, 2] * q[9]
        step_long += long_dir[r] * dp
        tool_long += long_dir[r] * p
    dq[6] = step_long + step.rail_return * (tool_long - step.rail_offset - q[0])


@inner
def _free_trial(state, kind, trial, dq, solver, net_f, ws, at_q):
    """The free-mode trial of the step dq from the state (q, B) into trial (tq, tB, tNs, Df):
    in collision mode the carriage chain is first closed on the carriage (a translation along
    the rail). Returns integrate's (status, iterations, closure errors) and the trial's least
    distance (its distances in Df; inf: it did not converge).
    """
    q, B = state[0], state[1]
    tq, tB, tNs, Df = trial
    carriage = net_f.end[1]
    for k in range(q.shape[0]):
        tq[k] = q[k]
    if kind != FREE:
        for k in range(3):
            tq[13 + k] = B[carriage, k, 3]
        rxyz_angles_into(B[carriage], tq, 16)
    status, it, pos, rot = integrate_ws(tq, dq, solver.robot, net_f, solver.step, tNs, tB, ws,
                                        at_q)
    if status != OK:
        return status, it, pos, rot, np.inf
    distances(tB, solver.walls, Df)
    return status, it, pos, rot, Df.min()


@njit(cache=True, inline='always')
def _allowed_at(i, smooth, schedule, frac, distmin, allowed):
    """Fill allowed (P, W) with each pair's distance to keep at point i: Distmin, or smooth
    activation's schedule where higher (in a sub-step, frac of the way from point i - 1's);
    whether any pair's is above Distmin.
    """
    P, W = allowed.shape
    target = schedule.target
    any_above = False
    for p in range(P):
        for w in range(W):
            a = distmin
            if smooth:
                a = max(target[i, p, w], distmin)
                if frac < 1.0:
                    before = max(target[i - 1, p, w], distmin)
                    a = before + frac * (a - before)
            allowed[p, w] = a
            any_above = any_above or a > distmin
    return any_above


@njit(cache=True, inline='always')
def _hold_choice(i, Df, dmin, distmin, target, smooth_above):
    """The pair to hold after a converged free trial with distances Df (P, W) and least dmin:
    (-1, -1) for none; the deepest pair inside Distmin, else with a smooth schedule above
    Distmin at point i (``smooth_above``) the pair whose target (N, P, W) is farthest above Df.
    """
    P, W = Df.shape
    hp, hw = -1, -1
    if dmin < distmin:
        best = np.inf
        for p in range(P):
            for w in range(W):
                if Df[p, w] < best:
                    best, hp, hw = Df[p, w], p, w
    elif smooth_above:
        best = -np.inf
        hp, hw = 0, 0
        for p in range(P):
            for w in range(W):
                v = target[i, p, w] - Df[p, w] if math.isfinite(target[i, p, w]) else -np.inf
                if v > best:
                    best, hp, hw = v, p, w
    return hp, hw


@njit(cache=True, inline='always')
def _clear(D, walls, p_held, w_held):
    """Whether every pair but (p_held, w_held) (none: -1) is at Distmin - 1e-9 or more."""
    for p in range(D.shape[0]):
        for w in range(D.shape[1]):
            if (p != p_held or w != w_held) and D[p, w] < walls.distmin - 1e-9:
                return False
    return True


@inner
def _keep_free(i, state, mode, work, log):
    """The free trial becomes the state (circuit 2 back to the carriage chain)."""
    tq, tB, tNs = work.trial[0], work.trial[1], work.trial[2]
    mode.floats[LAST_D_FREE] = np.nan
    if mode.ints[KIND] != FREE:
        event(log, i, EV_FREE, -1, -1)
        mode.ints[KIND] = FREE
    copy_qbn(tq, tB, tNs, state[0], state[1], state[2])
    D, Df = work.D, work.trial[3]
    for p in range(D.shape[0]):
        for w in range(D.shape[1]):
            D[p, w] = Df[p, w]
    work.flags[D_AT_STATE] = 1
    work.flags[TRIAL_AT_Q] = 1
    work.flags[HELD_AT_Q] = 0


@inner
def _hold(state, mode, solver, net_c, work, log):
    """One collision-mode step: the trajectory chain's work.dq[:6] with the held distance p_z
    driven to the mode's TARGET; where a target above Distmin cannot be reached (a thin
    margin: the self-motion near its end), Distmin itself, as the abrupt switch holds.
    """
    q, B, Ns = state
    dq, floats, distmin = work.dq, mode.floats, solver.walls.distmin
    moves = follows(solver.walls, mode.ints[PAIR_P], mode.ints[PAIR_W])
    if moves:
        # a curved wall or a sliding point: the chain moves to where the point is nearest
        set_collision(state, mode.ints[PAIR_P], mode.ints[PAIR_W], solver, net_c)
        work.flags[HELD_AT_Q] = 0
    save(work.snaps, work.slot[BEFORE], state, mode, net_c)
    # the chain's p_z is the point's distance: its clearance plus the point's radius
    radius = solver.walls.radius[mode.ints[PAIR_P]]
    dq[6] = floats[TARGET] + radius - q[15]
    status, it, pos, rot = integrate_ws(q, dq, solver.robot, net_c, solver.step, Ns, B,
                                        work.ws_h, work.flags[HELD_AT_Q] == 1)
    if status != OK and floats[TARGET] > distmin:
        restore(work.snaps, work.slot[BEFORE], state, mode, net_c)
        floats[TARGET] = distmin
        dq[6] = floats[TARGET] + radius - q[15]
        status, it, pos, rot = integrate_ws(q, dq, solver.robot, net_c, solver.step, Ns, B,
                                            work.ws_h, _runtime_false(q))
    if status == OK and moves:
        status, more, pos, rot = _on_the_band(state, mode, solver, net_c, work, radius,
                                              (pos, rot))
        it += more
    work.flags[HELD_AT_Q] = 1 if status == OK else 0
    if status != OK:
        log.fault[F_P1] = mode.ints[PAIR_P]
        log.fault[F_W1] = mode.ints[PAIR_W]
        log.fault[F_P2] = -1
        return fault(log, HELD_FAILED, status, it, pos, rot), it, pos, rot
    return DONE, it, pos, rot


@inner
def _on_the_band(state, mode, solver, net_c, work, radius, closure):
    """After a held step at a curved wall or of a sliding point: the chain held the point on the
    tangent plane of the step's start, which the wall curves away from (and the link's point
    nearest the wall has moved along it); moved to the tangent plane at the pair's closest
    points now, the step is corrected in place (the trajectory chain's goal unchanged) until
    the point's distance is the target to BAND_TOL (a few passes: the error falls with the
    square of the point's motion along the wall). Returns (status, iterations, closure errors:
    the step's ``closure`` when no pass was needed).
    """
    q, B, Ns = state
    dq = work.dq
    it, (pos, rot) = 0, closure
    keep = dq[:6].copy()
    for _ in range(BAND_PASSES):
        set_collision(state, mode.ints[PAIR_P], mode.ints[PAIR_W], solver, net_c)
        miss = mode.floats[TARGET] + radius - q[15]
        if abs(miss) <= BAND_TOL:
            break
        dq[:6] = 0.0
        dq[6] = miss
        status, more, pos, rot = integrate_ws(q, dq, solver.robot, net_c, solver.step, Ns, B,
                                              work.ws_h, _runtime_false(q))
        it += more
        if status != OK:
            for k in range(6):
                dq[k] = keep[k]
            return status, it, pos, rot
    for k in range(6):
        dq[k] = keep[k]
    return OK, it, pos, rot


@inner
def _activate(pw, d, state, mode, solver, nets, work, log):
    """Circuit 2 becomes the collision chain of the pair pw = (p, w) at distance d, after
    checking that the arm's self-motion (the rail's) moves that point along the wall's normal at
    all; where it does not and the torch's roll is a second redundant degree (``nets[3]``), the
    pair is to be held by the roll (ROLL_HELD, :func:`two_pairs_kernel.hold_three`).
    """
    p, w = pw
    ends = np.empty((solver.walls.body.shape[0], 2, 3))
    self_motion(state[0], solver, nets[0], ends)
    n, v = np.empty(3), np.empty(3)
    s = wall_normal_at(state[1], solver.walls, p, w, n)
    for r in range(3):
        v[r] = (1.0 - s) * ends[p, 0, r] + s * ends[p, 1, r]
    along = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
    speed = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    mode.ints[PAIR_P] = p
    mode.ints[PAIR_W] = w
    work.flags[HELD_AT_Q] = 0
    if abs(along) < 0.02 * max(1.0, speed):
        log.fault[F_P1] = p
        log.fault[F_W1] = w
        log.fault[F_VALUE] = d
        for r in range(3):
            log.fault[F_V + r] = v[r]
            log.fault[F_N + r] = n[r]
        if nets[3].end.shape[0] < 3:
            return UNCONTROLLABLE
        mode.ints[KIND] = ROLL_HELD        # the torch's roll may move it (two_pairs_kernel)
        return DONE
    set_collision(state, p, w, solver, nets[1])
    mode.ints[KIND] = ONE_PAIR
    return DONE


@inner
def _activate_and_hold(i, pw, state, mode, solver, nets, work, log):
    """Out of free mode (or of two held pairs: pw, else the first of them, alone) onto pair
    pw's collision chain if needed, then one held step toward the pair's allowed distance.
    """
    ints = mode.ints
    if ints[KIND] != ONE_PAIR:
        if pw[0] < 0:
            pw = (ints[PAIR_P], ints[PAIR_W])
        by_roll = ints[KIND] == ROLL_HELD and ints[PAIR_P] == pw[0] and ints[PAIR_W] == pw[1]
        code = _activate(pw, work.trial[3][pw[0], pw[1]], state, mode, solver, nets, work, log)
        if code != DONE:
            return code, 0, 0.0, 0.0
        if not (by_roll and ints[KIND] == ROLL_HELD):          # else: held so already
            event(log, i, EV_ROLL if ints[KIND] == ROLL_HELD else EV_COLLISION, pw[0], pw[1])
        ints[SKIP] = 0
        mode.floats[LAST_D_FREE] = np.nan
    mode.floats[TARGET] = work.allowed[ints[PAIR_P], ints[PAIR_W]]
    return _hold_pair(state, mode, solver, nets, work, log)


@njit(cache=True, inline='always')
def _hold_pair(state, mode, solver, nets, work, log):
    """The held step of the mode's pair: by the rail's self-motion (:func:`_hold`) or by the
    torch's roll (:func:`two_pairs_kernel.hold_three`).
    """
    if mode.ints[KIND] == ROLL_HELD:
        pair = (mode.ints[PAIR_P], mode.ints[PAIR_W])
        return hold_three(((np.int64(-1), np.int64(-1)), pair), state, mode, solver, nets,
                          work, log)
    return _hold(state, mode, solver, nets[1], work, log)


@njit(cache=True, inline='always')
def _hold_other(i, state, mode, solver, nets, work, log):
    """Another pair is inside Distmin after the held step (work.D, the held pair's not
    counted): the step again from before it holding that pair at Distmin, if that keeps the
    first pair at Distmin too; else, where the two-pair network exists (nets[2], three
    circuits), the step from before it holding both (:func:`two_pairs_kernel.both_pairs`).
    """
    D, walls = work.D, solver.walls
    first = (mode.ints[PAIR_P], mode.ints[PAIR_W])
    best, other = np.inf, (np.int64(0), np.int64(0))
    for p in range(D.shape[0]):
        for w in range(D.shape[1]):
            if (p != first[0] or w != first[1]) and D[p, w] < best:
                best, other = D[p, w], (p, w)
    snaps = work.snaps
    copy_qbn(snaps.q[work.slot[SAVED]], snaps.B[work.slot[SAVED]],
             snaps.Ns[work.slot[SAVED]], state[0], state[1], state[2])
    code = _activate(other, best, state, mode, solver, nets, work, log)
    it, pos, rot, d_first = 0, 0.0, 0.0, -np.inf
    if code == DONE:
        mode.floats[TARGET] = walls.distmin
        code, it, pos, rot = _hold_pair(state, mode, solver, nets, work, log)
    if code == DONE:
        distances(state[1], walls, D)
        d_first = D[first[0], first[1]]
        if d_first >= walls.distmin - 1e-9:
            event(log, i, EV_OTHER, other[0], other[1])
            work.flags[D_AT_STATE] = 1
            return DONE, it, pos, rot
    if nets[2].end.shape[0] == 3:
        return both_pairs(i, (first, other), state, mode, solver, nets, work, log)
    if code != DONE:
        return code, it, pos, rot
    log.fault[F_P1] = first[0]
    log.fault[F_W1] = first[1]
    log.fault[F_P2] = other[0]
    log.fault[F_W2] = other[1]
    log.fault[F_VALUE] = min(best, d_first)
    return TWO_PAIRS, it, pos, rot


@njit(cache=True, inline='always')
def _in_band(i, pw, state, mode, solver, nets, work, log):
    """Smooth activation's hold of pair pw while the free step is still outside Distmin; a
    refinement: where it does not converge or leaves a pair inside Distmin, everything is as
    before it and False is returned (the free step stands).
    """
    save(work.snaps, work.slot[SAVED], state, mode, nets[1])
    events = log.count[0]
    code, it, pos, rot = _activate_and_hold(i, pw, state, mode, solver, nets, work, log)
    if code == DONE:
        distances(state[1], solver.walls, work.D)
        if _clear(work.D, solver.walls, -1, -1):
            work.flags[D_AT_STATE] = 1
            return True, it, pos, rot
    restore(work.snaps, work.slot[SAVED], state, mode, nets[1])
    log.count[0] = events
    work.flags[HELD_AT_Q] = 0
    return False, it, pos, rot


@inner
def _wall_step(i, goal, state, mode, solver, nets, schedule, work, log):
    """One step with walls (Fig. 7.7), point i (-1: approaching the path, no schedule):
    returns (code, iterations, closure errors).
    """
    ints, floats, walls = mode.ints, mode.floats, solver.walls
    distmin, Df, flags = walls.distmin, work.trial[3], work.flags
    free_step(goal, state[0], nets[0], solver.step, work.dq)
    work.rail[0] = work.dq[6]
    smooth = schedule.smooth and i >= 0
    above = _allowed_at(i, smooth, schedule, floats[FRAC], distmin, work.allowed)
    kind = ints[KIND]
    status, it, pos, rot, dmin = -1, 0, 0.0, 0.0, np.inf
    if kind == ONE_PAIR and ints[SKIP] > 0 and not smooth:
        ints[SKIP] -= 1                    # the abrupt switch: it cannot be out yet
    else:
        status, it, pos, rot, dmin = _free_trial(state, kind, work.trial, work.dq, solver,
                                                 nets[0], work.ws, flags[TRIAL_AT_Q] == 1)
    have_free = status == OK
    flags[TRIAL_AT_Q] = 0
    flags[HAVE_FREE] = 1 if have_free else 0
    hp, hw = -1, -1
    if have_free:
        hp, hw = _hold_choice(i, Df, dmin, distmin, schedule.target, smooth and above)
    if (smooth and hp >= 0 and i >= schedule.to and Df[hp, hw] < distmin
            and not is_fixed(hp, state[0], mode, solver, nets[0])):
        return LOOKAHEAD, 0, 0.0, 0.0
    if hp >= 0 and smooth and dmin >= distmin:
        held, it_h, pos_h, rot_h = _in_band(i, (hp, hw), state, mode, solver, nets, work, log)
        if held:
            return DONE, it_h, pos_h, rot_h
        hp = -1
    if have_free and hp < 0:
        _keep_free(i, state, mode, work, log)
        return DONE, it, pos, rot
    if status != OK and status != -1 and kind == FREE:
        return fault(log, FREE_FAILED, status, it, pos, rot), it, pos, rot
    if have_free and kind == ONE_PAIR and not smooth:
        _skip_rule(Df, (ints[PAIR_P], ints[PAIR_W]), distmin, ints, floats)
    save(work.snaps, work.slot[SAVED], state, mode, nets[1])
    code, it, pos, rot = _activate_and_hold(i, (hp, hw), state, mode, solver, nets, work, log)
    if code != DONE:
        return code, it, pos, rot
    distances(state[1], walls, work.D)
    if _clear(work.D, walls, ints[PAIR_P], ints[PAIR_W]):
        flags[D_AT_STATE] = 1
        return DONE, it, pos, rot
    return _hold_other(i, state, mode, solver, nets, work, log)


@njit(cache=True, inline='always')
def _skip_rule(Df, pair, distmin, ints, floats):
    """The abrupt switch's skipped free trials: after a trial that left the held pair at d,
    skip as many points (at most 4) as, at the rate d changed, it cannot be out yet.
    """
    d = Df[pair[0], pair[1]]
    if math.isfinite(floats[LAST_D_FREE]):
        rate = abs(d - floats[LAST_D_FREE])
        ints[SKIP] = int(min(4.0, 0.5 * (distmin - d) / max(rate, 1e-12)))
    floats[LAST_D_FREE] = d


@inner
def _free_only_step(goal, state, solver, net_f, work, log):
    """One free-mode step, walls ignored (no walls, or smooth activation's look-ahead)."""
    q, B, Ns = state
    free_step(goal, q, net_f, solver.step, work.dq)
    status, it, pos, rot = integrate_ws(q, work.dq, solver.robot, net_f, solver.step, Ns, B,
                                        work.ws, work.flags[TRIAL_AT_Q] == 1)
    work.flags[TRIAL_AT_Q] = 1 if status == OK else 0
    work.flags[HAVE_FREE] = 0
    if status != OK:
        return fault(log, FREE_FAILED, status, it, pos, rot), it, pos, rot
    return DONE, it, pos, rot


@njit(cache=True, inline='always')
def _step(i, goal, state, mode, solver, nets, schedule, work, log):
    """One step to ``goal``: Fig. 7.7 with walls, else the free step."""
    work.flags[D_AT_STATE] = 0
    if mode.ints[USE_WALLS] == 1 and solver.walls.offsets.shape[0] > 0:
        return _wall_step(i, goal, state, mode, solver, nets, schedule, work, log)
    return _free_only_step(goal, state, solver, nets[0], work, log)


@njit(cache=True, inline='always')
def _capped(code, log):
    """Whether a step failed only on Algorithm 2's iteration cap (sub-steps may close it)."""
    return (code == FREE_FAILED or code == HELD_FAILED) and log.fault[F_STATUS] == CAP


@njit(cache=True, inline='always')
def advance(i, goal, state, mode, solver, nets, schedule, work, log):
    """Point i's step to ``goal`` (the trajectory chain's six joint values; i = -1 while
    approaching the path): :func:`_step`, and where it reaches Algorithm 2's iteration cap
    the step again from where it started in 2, 4, then 8 equal parts of the trajectory
    chain's motion (a transit, or the first free step out of collision mode, can be too large
    for the cap). Returns (DONE or a fault code, iterations, closure errors m, rad); after a
    fault the state is undefined (the caller goes back to its copy).
    """
    snaps, sub, flags = work.snaps, work.sub, work.flags
    mode.floats[FRAC] = 1.0
    save(snaps, work.slot[START], state, mode, nets[1])
    events = log.count[0]
    log.fault[F_SUBSTEPS] = 0.0
    code, it, pos, rot = _step(i, goal, state, mode, solver, nets, schedule, work, log)
    if not _capped(code, log):
        return code, it, pos, rot
    for parts in (2, 4, 8):
        restore(snaps, work.slot[START], state, mode, nets[1])
        log.count[0] = events
        flags[TRIAL_AT_Q], flags[HELD_AT_Q] = 0, 0
        for k in range(6):
            d = goal[k] - state[0][7 + k]
            sub[1, k] = state[0][7 + k]
            sub[2, k] = (d + math.pi) % (2.0 * math.pi) - math.pi if k >= 3 else d
        total = 0
        for k in range(1, parts + 1):
            mode.floats[FRAC] = k / parts
            for j in range(6):
                sub[0, j] = sub[1, j] + sub[2, j] * k / parts
            code, it, pos, rot = _step(i, sub[0], state, mode, solver, nets, schedule, work,
                                       log)
            if code != DONE:
                break
            total += it
        if code == DONE:
            flags[HAVE_FREE] = 0           # no free trial of the whole step
            mode.floats[FRAC] = 1.0
            return DONE, total, pos, rot
        if not _capped(code, log):
            return code, it, pos, rot
    log.fault[F_SUBSTEPS] = 1.0
    return code, it, pos, rot
