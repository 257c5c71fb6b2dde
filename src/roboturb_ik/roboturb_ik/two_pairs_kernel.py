"""Two pairs held at once, compiled (numba; seed 001, eq. 4.22 in two circuits): where holding
one (monitored point, wall) pair at Distmin leaves another inside it and the torch is free about
an axis off the wrist centre (a second redundant degree), circuit 3 becomes a second collision
chain and both distances are primary (the decision's branch, :func:`decision_kernel._hold_other`).

The two-pair network (``nets[2]``, :class:`network_kernel.Net` of three circuits) runs on a
state of 25 joints (``work.q2``: the decision's 19 and circuit 3's chain), its N_s 18 x 18;
both chains are set from the pairs' closest points at every step, so nothing of circuit 3 has
to be saved or restored.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.jit import inner

from .collision_kernel import distances, set_chain
from .decision_state import (
    BAND_PASSES,
    BAND_TOL,
    D_AT_STATE,
    DONE,
    EV_TWO,
    F_P1,
    F_P2,
    F_VALUE,
    F_W1,
    F_W2,
    HELD_AT_Q,
    HELD_FAILED,
    KIND,
    LAST_D_FREE,
    PAIR2_P,
    PAIR2_W,
    PAIR_P,
    PAIR_W,
    SAVED,
    SKIP,
    TARGET,
    THIRD_PAIR,
    TWO_PAIRS_HELD,
    event,
    fault,
    restore,
)
from .network_kernel import OK, _evaluate, _runtime_false, integrate_ws


@inner
def both_pairs(i, pairs, state, mode, solver, nets, work, log):
    """From the state before the step (slot SAVED), the step holding the two pairs at Distmin
    at once (:func:`_hold_two`); a third pair left inside Distmin is a fault (THIRD_PAIR).
    """
    restore(work.snaps, work.slot[SAVED], state, mode, nets[1])
    p1, w1 = pairs[0]
    p2, w2 = pairs[1]
    ints, walls, D = mode.ints, solver.walls, work.D
    held = (ints[KIND] == TWO_PAIRS_HELD
            and _same(ints[PAIR_P], ints[PAIR_W], p1, w1, ints[PAIR2_P], ints[PAIR2_W], p2, w2))
    ints[KIND] = TWO_PAIRS_HELD
    ints[PAIR_P], ints[PAIR_W], ints[PAIR2_P], ints[PAIR2_W] = p1, w1, p2, w2
    ints[SKIP] = 0
    mode.floats[LAST_D_FREE] = np.nan
    mode.floats[TARGET] = walls.distmin
    code, it, pos, rot = _hold_two(state, mode, solver, nets, work, log)
    if code != DONE:
        return code, it, pos, rot
    distances(state[1], walls, D)
    worst, at = np.inf, (np.int64(-1), np.int64(-1))
    for p in range(D.shape[0]):
        for w in range(D.shape[1]):
            if (p != p1 or w != w1) and (p != p2 or w != w2) and D[p, w] < worst:
                worst, at = D[p, w], (p, w)
    if worst < walls.distmin - 1e-9:
        log.fault[F_P1] = at[0]
        log.fault[F_W1] = at[1]
        log.fault[F_VALUE] = worst
        return THIRD_PAIR, it, pos, rot
    if held:
        # the same two pairs as before the step: the one-pair trials on the way are no switch
        n = log.count[0]
        while n > 0 and log.events[n - 1, 0] == i and log.events[n - 1, 1] != EV_TWO:
            n -= 1
        log.count[0] = n
    else:
        event(log, i, EV_TWO, p2, w2)
    work.flags[D_AT_STATE] = 1
    return DONE, it, pos, rot


@njit(cache=True, inline='always')
def _same(a_p, a_w, b_p, b_w, c_p, c_w, d_p, d_w):
    """Whether pairs {(a_p, a_w), (c_p, c_w)} and {(b_p, b_w), (d_p, d_w)} are the same two."""
    ab = a_p == b_p and a_w == b_w and c_p == d_p and c_w == d_w
    return ab or (a_p == d_p and a_w == d_w and c_p == b_p and c_w == b_w)


@njit(cache=True, inline='always')
def _hold_two(state, mode, solver, nets, work, log):
    """One step holding two pairs (seed 001, eq. 4.22 twice): the two-pair network (nets[2])
    has circuit 2's collision chain on the first pair and circuit 3's on the second, both set
    at the pairs' closest points now, their p_z primary (q2[15], q2[21]) and driven to the
    mode's TARGET with the trajectory chain's five (work.dq); joint 7 is secondary, the torch's
    roll about its axis the second self-motion. Curved walls and sliding points: corrected as
    :func:`_on_the_band` corrects one. The state gets the robot's joints and circuit 2's chain;
    its N_s is the one-pair network's at that posture (the two-pair N_s in work.Ns2).
    """
    q, B, Ns = state
    q2, Ns2, dq, ints = work.q2, work.Ns2, work.dq, mode.ints
    net2, net_c, walls = nets[2], nets[1], solver.walls
    first, second = (ints[PAIR_P], ints[PAIR_W]), (ints[PAIR2_P], ints[PAIR2_W])
    r1, r2 = walls.radius[first[0]], walls.radius[second[0]]
    for k in range(q.shape[0]):
        q2[k] = q[k]
    keep = dq[:5].copy()
    status, it, pos, rot = OK, 0, 0.0, 0.0
    for k in range(BAND_PASSES + 1):
        set_chain(q2, B, first, walls, net2, (np.int64(1), np.int64(13)))
        set_chain(q2, B, second, walls, net2, (np.int64(2), np.int64(19)))
        miss1 = mode.floats[TARGET] + r1 - q2[15]
        miss2 = mode.floats[TARGET] + r2 - q2[21]
        if k > 0 and max(abs(miss1), abs(miss2)) <= BAND_TOL:
            break
        if k > 0:
            dq[:5] = 0.0
        dq[5] = miss2
        dq[6] = miss1
        status, more, pos, rot = integrate_ws(q2, dq, solver.robot, net2, solver.step, Ns2, B,
                                              work.ws2, _runtime_false(q))
        it += more
        if status != OK:
            break
    dq[:5] = keep
    if status != OK:
        log.fault[F_P1], log.fault[F_W1] = first[0], first[1]
        log.fault[F_P2], log.fault[F_W2] = second[0], second[1]
        return fault(log, HELD_FAILED, status, it, pos, rot), it, pos, rot
    for k in range(q.shape[0]):
        q[k] = q2[k]
    net_c.end[1] = net2.end[1]
    for r in range(4):
        for c in range(4):
            net_c.T_base[1, r, c] = net2.T_base[1, r, c]
            net_c.T_end[1, r, c] = net2.T_end[1, r, c]
    ws_h = work.ws_h
    _evaluate(q, solver.robot, net_c, B, ws_h)
    for r in range(Ns.shape[0]):
        for c in range(Ns.shape[1]):
            Ns[r, c] = ws_h[0][r, net_c.sec[c]]
    work.flags[HELD_AT_Q] = 1
    return DONE, it, pos, rot
