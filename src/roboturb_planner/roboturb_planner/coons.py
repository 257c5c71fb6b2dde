"""The reference surface: a bilinearly blended Coons patch from boundary curves (seed 001, §2.2),
written as a Bézier network so that the intersection works on two Bézier surfaces.
"""

from __future__ import annotations

import numpy as np

from .bezier import BezierNetwork


def coons_grid(P: np.ndarray) -> np.ndarray:
    """Coons patch through the four border curves of the grid P (rows, cols, 3), evaluated at
    every node: C = ruled(u) + ruled(v) - bilinear(corners).
    """
    m, n = P.shape[:2]
    s = np.linspace(0.0, 1.0, n)[None, :, None]        # along u (columns)
    t = np.linspace(0.0, 1.0, m)[:, None, None]        # along v (rows)
    top, bottom = P[0][None], P[-1][None]              # v = 0, v = 1 curves (1, n, 3)
    left, right = P[:, 0][:, None], P[:, -1][:, None]  # u = 0, u = 1 curves (m, 1, 3)
    ruled_v = (1 - t) * top + t * bottom
    ruled_u = (1 - s) * left + s * right
    corners = ((1 - s) * (1 - t) * P[0, 0] + s * (1 - t) * P[0, -1]
               + (1 - s) * t * P[-1, 0] + s * t * P[-1, -1])
    return ruled_u + ruled_v - corners


def reference_surface(P: np.ndarray) -> BezierNetwork:
    """Bézier network of the Coons patch from the border of the measured grid (the original
    blade, estimated from the points outside the erosion).
    """
    return BezierNetwork.from_grid(coons_grid(P))
