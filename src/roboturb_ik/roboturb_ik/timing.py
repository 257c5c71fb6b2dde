"""Time scaling of a solved joint path so that it respects the joint limits.

The IK follows the plan's times; where the sampled joint velocities or accelerations would
exceed a fraction ``margin`` of the limits (URDF velocity, description acceleration), the
segments around those samples are stretched, as a time-optimal path parameterization would
slow that stretch down: later times shift, never earlier, and the joint path is unchanged.
No ROS imports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Retimed:
    """The new times (N,), velocities and accelerations (N, n), and what was slowed."""

    t: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    stretched: int          # segments made longer
    delay: float            # s added to the end time
    rounds: int


def derivatives(t: np.ndarray, q: np.ndarray, stop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Velocities and accelerations (N, n) by central differences, then zero at the ``stop``
    rows (where the torch stands still: the ends and every dwell).
    """
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    qd[stop] = 0.0
    qdd[stop] = 0.0
    return qd, qdd


def retime(t: np.ndarray, q: np.ndarray, vmax: np.ndarray, amax: np.ndarray, stop: np.ndarray,
           margin: float = 0.8, max_rounds: int = 200) -> Retimed:
    """Stretch segments until |qd| <= margin vmax and |qdd| <= margin amax at every sample.

    t (N,) strictly increasing, q (N, n), vmax and amax (n,) > 0, stop: indices held still.
    Raises ValueError if the limits cannot be met within ``max_rounds`` rounds.
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    vlim, alim = margin * np.asarray(vmax, float), margin * np.asarray(amax, float)
    dt = np.diff(t)
    # a segment takes at least as long as its largest joint step at the velocity limit
    dt_min = np.max(np.abs(np.diff(q, axis=0)) / vlim, axis=1)
    longer = dt_min > dt
    dt = np.maximum(dt, dt_min)
    for rounds in range(max_rounds + 1):
        tn = np.concatenate([[t[0]], t[0] + np.cumsum(dt)])
        qd, qdd = derivatives(tn, q, stop)
        ratio = np.maximum(np.max(np.abs(qd) / vlim, axis=1),
                           np.sqrt(np.max(np.abs(qdd) / alim, axis=1)))
        bad = np.flatnonzero(ratio > 1.0 + 1e-9)
        if bad.size == 0:
            return Retimed(tn, qd, qdd, int(longer.sum()), float(tn[-1] - t[-1]), rounds)
        # stretch the two segments around each offending sample (velocity ~ 1/T, acc ~ 1/T^2)
        f = np.ones(len(dt))
        grow = np.minimum(ratio[bad], 2.0) * 1.02
        left, right = bad - 1, bad
        ok_l, ok_r = left >= 0, right < len(dt)
        np.maximum.at(f, left[ok_l], grow[ok_l])
        np.maximum.at(f, right[ok_r], grow[ok_r])
        longer |= f > 1.0
        dt = dt * f
    raise ValueError(f'joint limits not met after {max_rounds} rounds of time scaling '
                     f'(worst ratio {ratio.max():.3f} at point {int(np.argmax(ratio))})')
