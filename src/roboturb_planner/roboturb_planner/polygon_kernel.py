"""Point-in-polygon by the crossing number, compiled (numba) and run without the GIL.

The even-odd rule over a closed polygon: a ray from the point towards +u crosses the polygon's
edges an odd number of times exactly when the point is inside. matplotlib's ``contains_points``
does the same test but holds the interpreter lock for the whole call (measured 160-330 ms
during a default plan), which stalled the planner node's parameter services; this kernel
releases it. The edges are binned by v, so each point meets only the edges of its bin.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def add_crossing_parity(poly: np.ndarray, pts: np.ndarray, count: np.ndarray) -> None:
    """count[i] += 1 for every point pts[i] inside the closed polygon ``poly``.

    poly: (m, 2) vertices (the closing edge from the last to the first is implied; a repeated
    first vertex adds a zero-length edge, which crosses nothing); pts: (n, 2); count: (n,) int.
    Points outside the polygon's bounding box are skipped. An edge (j, k) can cross the ray
    of a point at v only if min(v_j, v_k) <= v < max(v_j, v_k), so it is listed in every v-bin
    that range meets and a point tests the edges of its own bin: the same edges as all of them.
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
    bins = max(1, min(512, m // 4))
    width = (v_hi - v_lo) / bins
    if not width > 0.0:
        return                                   # a flat polygon encloses nothing
    first = np.empty(m, dtype=np.int64)
    last = np.empty(m, dtype=np.int64)
    sizes = np.zeros(bins + 1, dtype=np.int64)
    for k in range(m):
        j = k - 1 if k > 0 else m - 1
        a = min(poly[j, 1], poly[k, 1])
        b = max(poly[j, 1], poly[k, 1])
        first[k] = min(bins - 1, int(math.floor((a - v_lo) / width)))
        last[k] = min(bins - 1, int(math.floor((b - v_lo) / width)))
        for q in range(first[k], last[k] + 1):
            sizes[q + 1] += 1
    for q in range(bins):
        sizes[q + 1] += sizes[q]
    edges = np.empty(sizes[bins], dtype=np.int64)
    fill = sizes[:bins].copy()
    for k in range(m):
        for q in range(first[k], last[k] + 1):
            edges[fill[q]] = k
            fill[q] += 1
    for i in range(pts.shape[0]):
        u = pts[i, 0]
        v = pts[i, 1]
        if u < u_lo or u > u_hi or v < v_lo or v > v_hi:
            continue
        q = min(bins - 1, int(math.floor((v - v_lo) / width)))
        odd = False
        for e in range(sizes[q], sizes[q + 1]):
            k = edges[e]
            j = k - 1 if k > 0 else m - 1
            vk = poly[k, 1]
            vj = poly[j, 1]
            if (vk > v) != (vj > v):
                u_cross = poly[k, 0] + (v - vk) * (poly[j, 0] - poly[k, 0]) / (vj - vk)
                if u < u_cross:
                    odd = not odd
        if odd:
            count[i] += 1
