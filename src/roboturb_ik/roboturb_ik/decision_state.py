"""The compiled decision's state (seed 001, Fig. 7.7; :mod:`decision_kernel`): its mode, its
scratch (a structs.Work), the snapshots it rewinds to and its log (structs.Mode, structs.Snap,
structs.Log: numba structrefs, one reference each), the indices of their slots, their
constructors, the copies of the state and the log's writers.

The mode travels as :class:`structs.Mode`: ``ints`` (KIND: 0 free, 1 one pair held, 2 two
pairs, 3 one pair held by the torch's roll; SKIP, PAIR_P, PAIR_W, USE_WALLS, PAIR2_P, PAIR2_W:
the second held pair), ``floats``
(LAST_D_FREE: NaN none, TARGET m, FRAC) and ``fixed`` (P,): whether the self-motion leaves
each monitored point where it is (-1: not known yet). Circuit 2's collision chain lives in the
collision network's slot 1 (``nets[1]``: base frame, end body, end frame), changed in place on
activation; with two pairs held, the two-pair network (``nets[2]``) carries circuit 2's and
circuit 3's chains, set at every step from the pairs (no snapshot needs them). A decision that
fails returns a code (:data:`FAULT_TEXT`) with its figures in ``log.fault`` (F_*); the
switches it makes go to ``log.events`` (point, EV_*, pair).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from roboturb_description.bundles import made
from roboturb_description.jit import inner, kernel

from .collision_kernel import copy44
from .network_kernel import workspace
from .structs import LOG_FIELDS, MODE_FIELDS, Log, Mode, Snap, Work

# Mode.ints, Mode.floats
KIND, SKIP, PAIR_P, PAIR_W, USE_WALLS, PAIR2_P, PAIR2_W = 0, 1, 2, 3, 4, 5, 6
N_INTS = 7
# Mode.ints[KIND]: free; one pair held by the rail's self-motion (circuit 2's collision chain);
# two pairs (two_pairs_kernel); one pair held by the torch's roll (circuit 3's chain, the
# carriage chain in circuit 2: a point the rail's self-motion does not move)
FREE, ONE_PAIR, TWO_PAIRS_HELD, ROLL_HELD = 0, 1, 2, 3
LAST_D_FREE, TARGET, FRAC = 0, 1, 2
N_FLOATS = 3

# Work.flags: the free / held workspace holds its network at the state q (the last step ended
# there: Algorithm 2's first evaluation is skipped), whether the step's free trial stands
# in the records (converged, and not replaced by sub-steps), and whether Work.D holds the
# distances at the state the step ended in (the records take them, not measured again)
TRIAL_AT_Q, HELD_AT_Q, HAVE_FREE, D_AT_STATE = 0, 1, 2, 3
# Work.snaps' slots: a point's start (sub-steps), the state before a held step's activation
# (another pair, the in-band refinement), before the held integration (Distmin instead)
START, SAVED, BEFORE = 0, 1, 2
# The decision's switches (E, 4): (point, EV_*, monitored point, wall), count (1,); and the
# figures of a fault (F_*). EV_TWO: the pair given is held beside the one held before; EV_ROLL:
# the pair given is held by the torch's roll.
EV_FREE, EV_COLLISION, EV_OTHER, EV_TWO, EV_ROLL = 0, 1, 2, 3, 4

DONE, LOOKAHEAD, FREE_FAILED, HELD_FAILED, UNCONTROLLABLE, TWO_PAIRS, THIRD_PAIR = range(7)
FAULT_TEXT = {DONE: 'done', LOOKAHEAD: 'smooth activation needs a look-ahead',
              FREE_FAILED: 'free-mode step did not converge',
              HELD_FAILED: 'collision-mode step did not converge',
              UNCONTROLLABLE: 'the self-motion cannot move the point off the wall',
              TWO_PAIRS: 'two pairs need the collision chain',
              THIRD_PAIR: 'a third pair is inside Distmin with two held'}
# log.fault: integrate's status, iterations and closure errors; the pair(s); a distance (m);
# the point's self-motion velocity (3,); whether sub-steps were tried
F_STATUS, F_IT, F_POS, F_ROT, F_P1, F_W1, F_P2, F_W2, F_VALUE, F_V, F_SUBSTEPS, F_N = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13)
N_FAULT = 16

BAND_TOL = 1e-10            # m: a held point's distance to a curved wall, from its target
BAND_PASSES = 4             # the corrections of a held step at a curved wall


@kernel
def new_snaps(k, m, bodies, rows):
    """K empty :class:`Snap` slots for a state of m joints, ``bodies`` body poses and N_s of
    rows x rows (k, m, bodies, rows: run-time integers, never literals).
    """
    return Snap(np.zeros((k, m)), np.zeros((k, bodies, 4, 4)), np.zeros((k, rows, rows)),
                np.zeros((k, 4, 4)), np.zeros(k, dtype=np.int64), np.zeros((k, 4, 4)),
                np.zeros((k, N_INTS), dtype=np.int64), np.zeros((k, N_FLOATS)))


@kernel
def _log(events, count, fault):
    return Log(events, count, fault)


def new_log(events: int) -> Log:
    """A :class:`structs.Log` with room for ``events`` switches."""
    arrays = (np.zeros((events, 4), dtype=np.int64), np.zeros(1, dtype=np.int64),
              np.zeros(N_FAULT))
    return made(_log, LOG_FIELDS, arrays, [a.dtype for a in arrays])


@kernel
def _mode(ints, floats, fixed):
    return Mode(ints, floats, fixed)


def new_mode(ints: np.ndarray, floats: np.ndarray, fixed: np.ndarray) -> Mode:
    """A :class:`structs.Mode` of these arrays (int64 (7,), float (3,), int64 (P,))."""
    return made(_mode, MODE_FIELDS, (ints, floats, fixed), (np.int64, np.float64, np.int64))


@inner
def new_work(state, nets, P, W):
    """The :class:`Work` of decisions on this state (q, B, Ns) and nets (free, collision,
    two pairs, the roll's hold).
    """
    q, B, Ns = state
    m = q.shape[0]
    rows = Ns.shape[0]
    snaps = new_snaps(np.int64(3), m, B.shape[0], rows)    # (np.int64: not a literal)
    trial = (np.empty(m), np.empty_like(B), np.empty_like(Ns), np.empty((P, W)))
    m2, rows2 = nets[2].prim.shape[0] + nets[2].sec.shape[0], nets[2].sec.shape[0]
    return Work(workspace(m, nets[0].sec.shape[0]), workspace(m, nets[1].sec.shape[0]), trial,
                np.empty(7), np.empty((P, W)), np.empty((P, W)), np.empty((3, 6)),
                np.zeros(4, dtype=np.int64), snaps, np.arange(3), np.zeros(m2),
                np.zeros((rows2, rows2)), workspace(m2, rows2), np.zeros(1))


# --- the state's copies ----------------------------------------------------------------------
@inner
def copy_qbn(q, B, Ns, q_to, B_to, Ns_to):
    """q, B, Ns into q_to, B_to, Ns_to, element by element."""
    for k in range(q.shape[0]):
        q_to[k] = q[k]
    for b in range(B.shape[0]):
        for r in range(4):
            for c in range(4):
                B_to[b, r, c] = B[b, r, c]
    for r in range(Ns.shape[0]):
        for c in range(Ns.shape[1]):
            Ns_to[r, c] = Ns[r, c]


@kernel
def save(snaps, k, state, mode, net_c):
    """The state, the mode and circuit 2's collision chain into slot k of ``snaps``."""
    q, B, Ns = state
    copy_qbn(q, B, Ns, snaps.q[k], snaps.B[k], snaps.Ns[k])
    copy44(net_c.T_base[1], snaps.T_cb[k])
    copy44(net_c.T_end[1], snaps.T_end[k])
    snaps.end[k] = net_c.end[1]
    for j in range(N_INTS):
        snaps.ints[k, j] = mode.ints[j]
    for j in range(N_FLOATS):
        snaps.floats[k, j] = mode.floats[j]


@kernel
def restore(snaps, k, state, mode, net_c):
    """Back to slot k of ``snaps`` (:func:`save`)."""
    q, B, Ns = state
    copy_qbn(snaps.q[k], snaps.B[k], snaps.Ns[k], q, B, Ns)
    copy44(snaps.T_cb[k], net_c.T_base[1])
    copy44(snaps.T_end[k], net_c.T_end[1])
    net_c.end[1] = snaps.end[k]
    for j in range(N_INTS):
        mode.ints[j] = snaps.ints[k, j]
    for j in range(N_FLOATS):
        mode.floats[j] = snaps.floats[k, j]


# --- the log -----------------------------------------------------------------------------------
@njit(cache=True, inline='always')
def fault(log, code, status, it, pos, rot):
    """A fault's integrate figures (status, iterations, closure errors) into the log; code."""
    log.fault[F_STATUS] = status
    log.fault[F_IT] = it
    log.fault[F_POS] = pos
    log.fault[F_ROT] = rot
    return code


@njit(cache=True, inline='always')
def event(log, i, kind, p, w):
    """A switch at point i (EV_*, the pair (p, w)) into the log, while it has room."""
    n = log.count[0]
    if n < log.events.shape[0]:
        log.events[n, 0] = i
        log.events[n, 1] = kind
        log.events[n, 2] = p
        log.events[n, 3] = w
        log.count[0] = n + 1
