"""Point-in-polygon by the crossing number, compiled (numba) and run without the GIL.

The even-odd rule over a closed polygon: a ray from the point towards +u crosses the polygon's
edges an odd number of times exactly when the point is inside. matplotlib's ``contains_points``
does the same test but holds the interpreter lock for the whole call (measured 160-330 ms
during a default plan), which stalled the planner node's parameter services; this kernel
releases it.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def add_crossing_parity(poly: np.ndarray, pts: np.ndarray, count: np.ndarray) -> None:
    """count[i] += 1 for every point pts[i] inside the closed polygon ``poly``.

    poly: (m, 2) vertices (the closing edge from the last to the first is implied; a repeated
    first vertex adds a zero-length edge, which crosses nothing); pts: (n, 2); count: (n,) int.
    Points outside the polygon's bounding box are skipped without the edge loop.
    """
    m = poly.shape[0]
    if m < 3:
        return
    u_lo, v_lo = poly[0, 0], poly[0, 1]
    u_hi, v_hi = u_lo, v_lo
    for k in range(1, m):
        u_lo = min(u_lo, poly[k, 0])
        u_hi = max(u_hi, poly[k, 0])
        v_lo = min(v_lo, poly[k, 1])
        v_hi = max(v_hi, poly[k, 1])
    for i in range(pts.shape[0]):
        u = pts[i, 0]
        v = pts[i, 1]
        if u < u_lo or u > u_hi or v < v_lo or v > v_hi:
            continue
        odd = False
        j = m - 1
        for k in range(m):
            vk = poly[k, 1]
            vj = poly[j, 1]
            if (vk > v) != (vj > v):
                u_cross = poly[k, 0] + (v - vk) * (poly[j, 0] - poly[k, 0]) / (vj - vk)
                if u < u_cross:
                    odd = not odd
            j = k
        if odd:
            count[i] += 1
