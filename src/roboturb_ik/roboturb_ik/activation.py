"""Smooth activation's schedule: how far above Distmin each held pair is kept along a path.

The look-ahead of RoboturbIK._schedule_episode gives the push R = max(0, Distmin - d) each
(monitored point, wall) pair needs along the path; the collision chain then holds the pair at
d + W, with W a smooth cover of R (its closing by parabolas), so that the share of the
redundancy the chain takes grows and fades without the abrupt switch's jump (Fig. 7.7).
"""

from __future__ import annotations

import math

import numpy as np


def _dilate(t: np.ndarray, f: np.ndarray, a: float) -> np.ndarray:
    """max_j f[j] - a/2 (t - t_j)^2 along axis 0 (f (N, ...), t (N,) increasing)."""
    out = f.copy()
    reach = math.sqrt(2.0 * max(float(f.max(initial=0.0)) - float(f.min(initial=0.0)), 0.0) / a)
    span = int(np.max(np.searchsorted(t, t + reach) - np.arange(len(t)), initial=0))
    for off in range(1, span + 1):
        dt2 = (t[off:] - t[:-off]) ** 2
        dt2 = dt2.reshape((-1,) + (1,) * (f.ndim - 1))
        np.maximum(out[:-off], f[off:] - 0.5 * a * dt2, out=out[:-off])
        np.maximum(out[off:], f[:-off] - 0.5 * a * dt2, out=out[off:])
    return out


# s: a longer step between two points (a dwell, a transit) counts as this long for the cover,
# which therefore rises or falls in it no more than in one welding step: with curvature a, a
# cover that began inside a 0.5 s dwell would meet its first point a dt^2 above the free
# distance, the velocity a dt (25 mm/s at a = 0.05) added at once
LONG_STEP_S = 0.2


def cover_time(t: np.ndarray) -> np.ndarray:
    """The times (N,) s the cover is built on: t with every step longer than LONG_STEP_S
    shortened to it (the same where no step is longer).
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 2 or np.diff(t).max() <= LONG_STEP_S:
        return t
    return t[0] + np.concatenate([[0.0], np.cumsum(np.minimum(np.diff(t), LONG_STEP_S))])


def activation_schedule(t: np.ndarray, R: np.ndarray, accel: float) -> np.ndarray:
    """A smooth cover W of the push R (N, ...) each pair needs along the path (m, times t
    (N,) s): R's closing by parabolas, dilated with curvature ``accel`` then eroded with
    2 accel (erosion(dilation(R)) >= R when the second curvature is the larger), so W rises
    before R does and its second derivative stays within about 2 accel (m/s^2) instead of
    the abrupt switch's kink: the velocity collision control adds changes by at most about
    2 accel dt per point. Built on :func:`cover_time` (a dwell counts as one step). From the
    path's start W rises as accel t^2 / 2 at most, so there it can be below R (Distmin then
    holds).
    """
    R = np.asarray(R, dtype=float)
    if not np.any(R > 0):
        return np.zeros_like(R)
    t = cover_time(t)
    up = _dilate(t, R, accel)
    W = -_dilate(t, -up, 2.0 * accel)
    # the path starts with no push: W may rise from there no faster (where R does, Distmin
    # is held as the abrupt switch holds it, as the approach to the first pose left it)
    start = 0.5 * accel * (t - t[0]) ** 2
    return np.minimum(W, start.reshape((-1,) + (1,) * (R.ndim - 1)))
