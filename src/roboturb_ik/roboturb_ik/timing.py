"""Time scaling of a solved joint path so that it respects the joint limits.

The IK follows the plan's times; where the sampled joint velocities or accelerations would
exceed a fraction ``margin`` of the limits (URDF velocity, description acceleration) anywhere
along the motion the driver runs between the samples (its quintic segments,
:mod:`roboturb_msgs_py.interpolation`), those segments are stretched, as a time-optimal path
parameterization would slow that stretch down: later times shift, never earlier, and the joint
path is unchanged. No ROS imports.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from roboturb_msgs_py.interpolation import (
    acceleration_peaks,
    trajectory_segments,
    velocity_peaks,
)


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
    """Velocities and accelerations (N, n) of the path through q that stands still at the
    ``stop`` rows (the ends and every dwell): between two consecutive stops the C2 cubic
    spline through the points with zero velocity at both ends (clamped); zero velocity and
    acceleration at the stops. The driver's quintic segments through these values are that
    spline itself away from the stops (a cubic's own end values give back the cubic).
    """
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    stops = np.unique(np.asarray(stop, dtype=np.int64))
    for a, b in zip(stops[:-1], stops[1:]):
        if b - a < 2:
            continue                      # one segment from rest to rest: the quintic alone
        spline = CubicSpline(t[a:b + 1], q[a:b + 1], axis=0, bc_type='clamped')
        qd[a + 1:b] = spline(t[a + 1:b], 1)
        qdd[a + 1:b] = spline(t[a + 1:b], 2)
    return qd, qdd


def segment_ratios(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
                   vlim: np.ndarray, alim: np.ndarray) -> np.ndarray:
    """How far each segment of the interpolated motion (S,) goes past the limits: the largest
    |qd| / vlim and sqrt(|qdd| / alim) over the segment as the driver runs it (quintic).
    """
    T = np.diff(t)
    coeffs = trajectory_segments(t, q, qd, qdd)
    v = velocity_peaks(T, coeffs)
    a, _ = acceleration_peaks(T, coeffs)
    return np.maximum(np.max(v / vlim, axis=1), np.sqrt(np.max(a / alim, axis=1)))


def retime(t: np.ndarray, q: np.ndarray, vmax: np.ndarray, amax: np.ndarray, stop: np.ndarray,
           margin: float = 0.8, max_rounds: int = 200) -> Retimed:
    """Stretch segments until |qd| <= margin vmax and |qdd| <= margin amax everywhere along
    the interpolated motion (:func:`segment_ratios`).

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
        ratio = segment_ratios(tn, q, qd, qdd, vlim, alim)
        bad = np.flatnonzero(ratio > 1.0 + 1e-9)
        if bad.size == 0:
            return Retimed(tn, qd, qdd, int(longer.sum()), float(tn[-1] - t[-1]), rounds)
        # velocity ~ 1/T, acceleration ~ 1/T^2 (ratio holds its square root)
        f = np.ones(len(dt))
        f[bad] = np.minimum(ratio[bad], 2.0) * 1.02
        longer |= f > 1.0
        dt = dt * f
    raise ValueError(f'joint limits not met after {max_rounds} rounds of time scaling '
                     f'(worst ratio {ratio.max():.3f} on segment {int(np.argmax(ratio))})')
