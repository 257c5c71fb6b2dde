"""One pass over a grid's points for the contract's missing-point rule, compiled (numba).

A point is missing when any of its coordinates is not finite; the contract sends it NaN in all
three (ARCHITECTURE.md, `/roboturb/surface/grid`). The encoder and the decoder both need
whether any point is missing (``is_dense``) and whether some missing point is not NaN in all
three yet (then a fixed copy is made). numpy needs several passes and temporaries for that; this
kernel reads each point once, without branches, so LLVM vectorizes it (0.66 ms for a million
points here, about one memory pass), and releases the interpreter lock.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def count_missing(flat: np.ndarray) -> tuple[int, int]:
    """(points with a non-finite coordinate, of them the points not NaN in all three).

    flat: (3 n,) float32 or float64, the points' x, y, z one after another. ``v - v`` is 0
    exactly for a finite v (inf - inf and NaN give NaN), and ``v != v`` only for NaN: both are
    plain comparisons, so a huge finite point is finite and the loop has no branch.
    """
    missing = 0
    to_fix = 0
    for i in range(flat.size // 3):
        x = flat[3 * i]
        y = flat[3 * i + 1]
        z = flat[3 * i + 2]
        finite = ((x - x) == 0) & ((y - y) == 0) & ((z - z) == 0)
        all_nan = (x != x) & (y != y) & (z != z)
        missing += not finite
        to_fix += (not finite) & (not all_nan)
    return missing, to_fix


@njit(cache=True, nogil=True)
def set_missing_nan(flat: np.ndarray) -> None:
    """In place: every point of ``flat`` (3 n,) with a non-finite coordinate becomes all NaN."""
    for i in range(flat.size // 3):
        x = flat[3 * i]
        y = flat[3 * i + 1]
        z = flat[3 * i + 2]
        if not (((x - x) == 0) & ((y - y) == 0) & ((z - z) == 0)):
            flat[3 * i] = np.nan
            flat[3 * i + 1] = np.nan
            flat[3 * i + 2] = np.nan
