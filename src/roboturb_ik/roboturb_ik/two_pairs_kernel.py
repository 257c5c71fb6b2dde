"""The torch's roll as a second redundant degree, compiled (numba; seed 001, eq. 4.22 in two
circuits): with the torch free about an axis off the wrist centre, circuit 3 is a collision
chain of its own, its distance primary and joint 7 secondary.

* Two pairs held at once (``nets[2]``): where holding one (monitored point, wall) pair at
  Distmin leaves another inside it, circuit 2's collision chain holds the first and circuit
  3's the second (the decision's branch, :func:`decision_kernel._hold_other`).
* One pair held by the roll (``nets[3]``): a point the rail's self-motion does not move (the
  wrist centre: fixed by the torch pose when the roll is too) is held by circuit 3's chain while
  circuit 2 stays the carriage chain, its p_y the rail's step (eq. 7.1).

Both networks (:class:`network_kernel.Net` of three circuits) run on a state of 25 joints
(``work.q2``: the decision's 19 and circuit 3's chain), their N_s 18 x 18; the chains are set
from the pairs' closest points (and the carriage) at every step, so nothing of circuit 3 has
to be saved or restored.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.jit import inner
from roboturb_description.kernels import rxyz_angles_into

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
    TRIAL_AT_Q,
    TWO_PAIRS_HELD,
    UNCONTROLLABLE,
    event,
    fault,
    restore,
)
from .network_kernel import OK, SINGULAR, _evaluate, _runtime_false, integrate_ws


@inner
def both_pairs(i, pairs, state, mode, solver, nets, work, log):
    """From the state before the step (slot SAVED), the step holding the two pairs at Distmin
    at once (:func:`hold_three`); a third pair left inside Distmin is a fault (THIRD_PAIR).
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
    code, it, pos, rot = hold_three(((p1, w1), (p2, w2)), state, mode, solver, nets, work, log)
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


@inner
def hold_three(pairs, state, mode, solver, nets, work, log):
    """One step on a three-circuit network, circuit 3's collision chain on pairs[1]'s pair, the
    trajectory chain's five from work.dq, joint 7 secondary (:func:`_three_circuits`):

    * pairs[0] a pair: two held (seed 001, eq. 4.22 twice; ``nets[2]``), circuit 2's collision
      chain on it. The state's N_s is then the one-pair network's at the posture reached.
    * pairs[0] = (-1, -1): pairs[1] held by the torch's roll (``nets[3]``), circuit 2 the
      carriage chain closed on the carriage, its p_y the free step's rail step (work.rail). A
      singular N_s (the roll does not move the point either) is the pair's UNCONTROLLABLE,
      whose figures the activation wrote. The state's N_s is then the free network's.

    The three-circuit N_s is in work.Ns2. One compiled function for both: every library that
    calls it holds its code once.
    """
    q, B = state[0], state[1]
    first, second = pairs
    two = first[0] >= 0
    net = nets[2] if two else nets[3]
    q2 = work.q2
    for k in range(q.shape[0]):
        q2[k] = q[k]
    if not two:
        carriage = net.end[1]
        for k in range(3):
            q2[13 + k] = B[carriage, k, 3]
        rxyz_angles_into(B[carriage], q2, 16)
    status, it, pos, rot = _three_circuits(pairs, B, mode, solver, net, work)
    work.flags[HELD_AT_Q] = 0
    if status == SINGULAR and not two:
        return UNCONTROLLABLE, it, pos, rot
    if status != OK:
        held = first if two else second
        log.fault[F_P1], log.fault[F_W1] = held[0], held[1]
        log.fault[F_P2], log.fault[F_W2] = (second[0] if two else -1), second[1]
        return fault(log, HELD_FAILED, status, it, pos, rot), it, pos, rot
    net_c = nets[1]
    if two:
        net_c.end[1] = net.end[1]
        for r in range(4):
            for c in range(4):
                net_c.T_base[1, r, c] = net.T_base[1, r, c]
                net_c.T_end[1, r, c] = net.T_end[1, r, c]
    _back_to_the_state(state, q2, solver, net_c if two else nets[0],
                       work.ws_h if two else work.ws)
    work.flags[HELD_AT_Q] = 1 if two else 0
    work.flags[TRIAL_AT_Q] = 0
    return DONE, it, pos, rot


@njit(cache=True, inline='always')
def _three_circuits(pairs, B, mode, solver, net, work):
    """Algorithm 2 on a three-circuit network from work.q2: circuit 3's collision chain on
    pairs[1] and, where pairs[0] is a pair (else circuit 2 is the carriage chain, its p_y the
    rail's step work.rail), circuit 2's on pairs[0]; the chains set at the pairs' closest
    points, their p_z driven to the mode's TARGET with the trajectory chain's five (work.dq),
    then corrected as :func:`decision_kernel._on_the_band` corrects one (curved walls, sliding
    points). Returns integrate's (status, iterations, closure errors).
    """
    q2, dq, walls, target = work.q2, work.dq, solver.walls, mode.floats[TARGET]
    first, second = pairs
    two = first[0] >= 0
    keep = dq[:5].copy()
    status, it, pos, rot = OK, 0, 0.0, 0.0
    for k in range(BAND_PASSES + 1):
        miss1 = 0.0
        if two:
            set_chain(q2, B, first, walls, net, (np.int64(1), np.int64(13)))
            miss1 = target + walls.radius[first[0]] - q2[15]
        set_chain(q2, B, second, walls, net, (np.int64(2), np.int64(19)))
        miss2 = target + walls.radius[second[0]] - q2[21]
        if k > 0 and max(abs(miss1), abs(miss2)) <= BAND_TOL:
            break
        if k > 0:
            dq[:5] = 0.0
        dq[5] = miss2
        dq[6] = miss1 if two else (work.rail[0] if k == 0 else 0.0)
        status, more, pos, rot = integrate_ws(q2, dq, solver.robot, net, solver.step, work.Ns2,
                                              B, work.ws2, _runtime_false(q2))
        it += more
        if status != OK:
            break
    for k in range(5):
        dq[k] = keep[k]
    return status, it, pos, rot


@njit(cache=True, inline='always')
def _back_to_the_state(state, q2, solver, net, ws):
    """The state's joints from q2's first 19, its body poses and N_s those of the two-circuit
    network ``net`` there (evaluated on its workspace ``ws``).
    """
    q, B, Ns = state
    for k in range(q.shape[0]):
        q[k] = q2[k]
    _evaluate(q, solver.robot, net, B, ws)
    for r in range(Ns.shape[0]):
        for c in range(Ns.shape[1]):
            Ns[r, c] = ws.N[r, net.sec[c]]
