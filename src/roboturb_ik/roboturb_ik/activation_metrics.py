"""Measures of a solved path's collision activations, for the report and the tests.

What the collision chain adds to the joint velocities, from a solve's records: the joints q,
the free-mode trial's joints q_free_step from the same state at each point (Fig. 7.7) and the
held pair per point (``active``). Velocities are rad/s, m/s for the rail.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def collision_velocity(t: np.ndarray, q: np.ndarray, q_free_step: np.ndarray) -> np.ndarray:
    """The joint velocity the collision chain added on each step (N-1, 7), rad/s (m/s for the
    rail): the step's end q less the free-mode trial's from the same state (Fig. 7.7), over
    the step's time; 0 where the free step was kept, NaN where no free trial was made.
    """
    return (q[1:] - q_free_step[1:]) / np.diff(t)[:, None]


def _episodes(active: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) held point of each stretch of collision control (active (N, 2))."""
    held = np.asarray(active)[:, 0] >= 0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], held.astype(int), [0]])))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def activation_jumps(t: np.ndarray, q: np.ndarray, q_free_step: np.ndarray,
                     active: np.ndarray) -> list[tuple[int, float]]:
    """(first held point, jump) of each collision activation (rad/s, m/s for the rail): the
    joint velocity the collision chain adds on the step into its first point
    (:func:`collision_velocity`; on the step before, it added none). The abrupt switch adds
    at once what cancels the free approach; smooth activation starts from a schedule that
    rises from zero.
    """
    c = collision_velocity(t, q, q_free_step)
    out = []
    for k, _ in _episodes(active):
        if k > 0 and np.all(np.isfinite(c[k - 1])):
            out.append((k, float(np.abs(c[k - 1]).max())))
    return out


def activation_jump(t: np.ndarray, q: np.ndarray, q_free_step: np.ndarray,
                    active: np.ndarray) -> float:
    """The largest joint-velocity jump at a collision activation (:func:`activation_jumps`)."""
    return max((j for _, j in activation_jumps(t, q, q_free_step, active)), default=0.0)


def engaged_velocity_change(t: np.ndarray, q: np.ndarray, q_free_step: np.ndarray,
                            active: np.ndarray) -> float:
    """The largest change, from one step to the next while collision control stays on, of
    the joint velocity the collision chain adds (rad/s, m/s for the rail). Holding a point
    at a wall, the chain cancels what the path asks of it, so this follows the path (a
    bead's turn-around) as much as the activation law.
    """
    c = collision_velocity(t, q, q_free_step)
    worst = 0.0
    for a, b in _episodes(active):
        if b > a:
            d = np.abs(np.diff(c[a - 1 if a > 0 else 0:b], axis=0)).max(axis=1)
            d = d[np.isfinite(d)]
            worst = max(worst, float(d.max(initial=0.0)))
    return worst


def switch_velocity_change(t: np.ndarray, q: np.ndarray, switches: Sequence[int],
                           t_free: np.ndarray, q_free: np.ndarray) -> float:
    """The largest change of a joint velocity across a switch into collision mode (points
    ``switches``), less the free solution's change there (rad/s, m/s for the rail): the raw
    measure, which also counts what the path itself asks at that point (a turn-around).
    """
    def velocity(tt, qq):
        return np.diff(qq, axis=0) / np.diff(tt)[:, None]
    qd, qd_free = velocity(t, q), velocity(t_free, q_free)
    points = [k for k in switches if 0 < k < len(qd)]
    return max((float(np.max(np.abs(qd[k] - qd[k - 1]) - np.abs(qd_free[k] - qd_free[k - 1])))
                for k in points), default=0.0)
