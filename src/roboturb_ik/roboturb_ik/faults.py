"""The compiled decision's log in words (seed 001, Fig. 7.7): the switches between free and
collision mode, and the :class:`IKError` of a fault, with the figures the kernel wrote into
``log.fault`` (:mod:`decision_state`'s F_* slots).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from . import decision_state as ds
from . import network_kernel
from .solver_state import CHAIN_JOINTS
from .solver_types import IKError, condition_numbers

PairName = Callable[[tuple[int, int]], str]


def switches(log: ds.Log, pair_name: PairName) -> list[tuple[int, str]]:
    """The log's switches as (point, 'free' / 'collision' / 'collision <pair>' / 'two pairs,
    also <pair>' / 'collision <pair>, held by the torch roll'); pair_name names a (monitored
    point, wall) pair.
    """
    names = {ds.EV_FREE: 'free', ds.EV_COLLISION: 'collision'}
    out = []
    for i, kind, p, w in log.events[:int(log.count[0])]:
        said = names.get(int(kind))
        if said is None:
            said = {ds.EV_TWO: 'two pairs, also {}',
                    ds.EV_ROLL: 'collision {}, held by the torch roll'}.get(
                int(kind), 'collision {}').format(pair_name((int(p), int(w))))
        out.append((int(i), said))
    return out


def fault_error(code: int, log: ds.Log, at: tuple, pair_name: PairName,
                distmin: float) -> IKError:
    """The IKError of a decision's fault (:data:`decision_state.FAULT_TEXT`) at ``at`` =
    (point index, layer); distmin (m): the solver's.
    """
    f = log.fault
    first = (int(f[ds.F_P1]), int(f[ds.F_W1]))
    if code in (ds.FREE_FAILED, ds.HELD_FAILED):
        where = 'free mode' if code == ds.FREE_FAILED else f'collision mode, {pair_name(first)}'
        if code == ds.HELD_FAILED and f[ds.F_P2] >= 0:
            where += f' and {pair_name((int(f[ds.F_P2]), int(f[ds.F_W2])))}'
        closure = max(f[ds.F_POS], f[ds.F_ROT])
        # beyond a metre (radian) the iteration ran away: its last figure means nothing
        said = 'the closure diverged' if closure > 1.0 else f'closure {closure:.3e}'
        reason = (f'{network_kernel.STATUS_TEXT[int(f[ds.F_STATUS])]} after '
                  f'{int(f[ds.F_IT])} iterations ({said}, {where})')
        if f[ds.F_SUBSTEPS]:
            reason += '; also in 8 sub-steps'
    elif code == ds.UNCONTROLLABLE:
        v, n = f[ds.F_V:ds.F_V + 3], f[ds.F_N:ds.F_N + 3]
        reason = (f'{pair_name(first)}: {f[ds.F_VALUE]:.4f} m, closer than Distmin '
                  f'({distmin} m), and the arm\'s self-motion moves this point by '
                  f'{np.round(v, 3).tolist()} m per m of rail, {n @ v:.3g} along the wall '
                  f'normal {np.round(n, 3).tolist()}: the redundancy cannot hold it there '
                  '(a point on the spherical wrist or the torch is fixed by the torch '
                  'pose; the elbow moves along the rail, not vertically)')
    elif code == ds.THIRD_PAIR:
        reason = (f'{pair_name(first)}: {f[ds.F_VALUE]:.4f} m, closer than Distmin '
                  f'({distmin} m), with two other pairs held at Distmin: the arm has two '
                  'redundant degrees with the torch free about its axis, so two points at most '
                  'can be held at once')
    else:
        other = (int(f[ds.F_P2]), int(f[ds.F_W2]))
        reason = (f'{pair_name(first)} and {pair_name(other)} both need the '
                  f'collision chain (holding one leaves the other at {f[ds.F_VALUE]:.4f} m '
                  f'< Distmin {distmin} m): the arm has one redundant joint, so one '
                  'point can be held at a wall at a time (two with a torch free about an '
                  'axis off the wrist centre)')
    return IKError(reason, *at)


def state_names(robot_joints: Sequence[str]) -> list[str]:
    """Names of the solver state's joints: the robot's, then the trajectory chain's and
    circuit 2's (solver_state's layout).
    """
    return [*robot_joints, *(f'trajectory chain {j}' for j in CHAIN_JOINTS),
            *(f'circuit 2 {j}' for j in CHAIN_JOINTS)]


def conditioning(code: int, Ns: np.ndarray, sec: np.ndarray, names: Sequence[str]) -> str:
    """Words on N_s over the points before a step that did not converge (``code``
    FREE_FAILED or HELD_FAILED; any other: ''), '' unless they say
    the network nears a singularity (its condition number rose by half or passed 1e4): the
    numbers, and the secondary joints that move most along N_s's weakest direction (its
    smallest singular value's right vector: what the constraints hardly determine, e.g. a
    stretched elbow). Ns: (k, 12, 12) of those points; sec: the state's secondary joints.
    """
    if code not in (ds.FREE_FAILED, ds.HELD_FAILED) or len(Ns) < 2 or not np.isfinite(Ns).all():
        return ''
    cond = condition_numbers(Ns)
    if not (cond[-1] > 1.5 * cond[0] or cond[-1] > 1e4):
        return ''
    weakest = np.linalg.svd(Ns[-1])[2][-1]
    top = np.argsort(-np.abs(weakest))[:2]
    moved = ', '.join(f'{names[sec[k]]} {abs(weakest[k]):.2f}' for k in top)
    return (f"; the network nears a singular posture: N_s's condition number over the "
            f"{len(cond)} points before {', '.join(f'{c:.3g}' for c in cond)}, its weakest "
            f'direction mostly {moved}')
