"""The checks of what the Roboturb solver is given and returns (seed 001, §7): a path's poses
and times and the initial joints, its reach from the shoulder, the solved joints' limits. Each
failure is an :class:`IKError` naming the point and what is wrong.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from roboturb_description.model import Model

from .solver_types import IKError


def checked_inputs(targets, t, q_init: Sequence[float], layer
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(targets (N, 4, 4), t (N,), q7 (7,)) as C-contiguous arrays, or IKError naming what is
    wrong. A plan's field (``plan['t']``) is a strided view: passed on, the compiled run would
    compile again for it (numba types an array by its layout), seconds inside a solve.
    """
    targets = np.ascontiguousarray(targets, dtype=float)
    t = np.ascontiguousarray(t, dtype=float)
    n = len(targets)
    if targets.shape != (n, 4, 4) or t.shape != (n,) or n < 2:
        raise IKError(f'need at least 2 poses (N, 4, 4) with N times, got {targets.shape} '
                      f'and {t.shape}', layer=layer)
    bad = np.flatnonzero(~np.isfinite(targets).all(axis=(1, 2)))
    if bad.size:
        raise IKError('target pose is not finite', int(bad[0]), layer)
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise IKError('times not strictly increasing', int(bad[0]) + 1, layer)
    q7 = np.asarray(q_init, dtype=float).copy()
    if q7.shape != (7,) or not np.all(np.isfinite(q7)):
        raise IKError(f'initial configuration must be 7 finite values, got {q7.tolist()}',
                      layer=layer)
    return targets, t, q7


def check_reach(targets: np.ndarray, shoulder: np.ndarray, reach: float, model: Model,
                layer) -> None:
    """Every pose within ``reach`` (m) of the shoulder's rail-parallel axis through
    ``shoulder`` (3,), and along the rail within its limits plus the reach.
    """
    # The rail (y) makes the reach a cylinder about the shoulder's rail-parallel axis.
    d = targets[:, :3, 3] - shoulder
    r = np.hypot(d[:, 0], d[:, 2])
    bad = np.flatnonzero(r > reach)
    if bad.size:
        k = int(bad[0])
        raise IKError(f'unreachable pose: {r[k]:.3f} m from the shoulder axis, reach is '
                      f'{reach:.3f} m', k, layer)
    lim = model.limits.get(model.joints[0].name)
    if lim is not None:
        y = targets[:, 1, 3]
        bad = np.flatnonzero((y < lim.lower - reach) | (y > lim.upper + reach))
        if bad.size:
            raise IKError(f'unreachable pose: y = {y[bad[0]]:.3f} m beyond the rail',
                          int(bad[0]), layer)


def check_limits(q: np.ndarray, model: Model, layer) -> None:
    """Every joint of the solved path q (N, 7) within its limits."""
    for k, j in enumerate(model.joints):
        lim = model.limits.get(j.name)
        if lim is None:
            continue
        bad = np.flatnonzero((q[:, k] < lim.lower) | (q[:, k] > lim.upper))
        if bad.size:
            i = int(bad[0])
            raise IKError(f'{j.name} = {q[i, k]:.4f} outside its limits '
                          f'[{lim.lower}, {lim.upper}]', i, layer)
