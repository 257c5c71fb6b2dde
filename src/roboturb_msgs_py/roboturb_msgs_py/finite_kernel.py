"""One pass over a grid's points for the contract's missing-point rule, compiled (numba).

A point is missing when any of its coordinates is not finite; the contract sends it NaN in all
three (ARCHITECTURE.md, `/roboturb/surface/grid`). The encoder and the decoder both need
whether any point is missing (``is_dense``) and whether some missing point is not NaN in all
three yet (then a fixed copy is made). numpy needs several passes and temporaries for that; this
kernel reads each point once, without branches, so LLVM vectorizes it (0.66 ms for a million
points here, about one memory pass), and releases the interpreter lock. The encoder's copy into
the message buffer is fused with its check (:func:`copy_missing_nan`): one pass, not two.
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


@njit(cache=True, nogil=True)
def copy_missing_nan(src: np.ndarray, dst: np.ndarray) -> int:
    """Copy src into dst as float32, every missing point all NaN, in one pass; return the number
    of missing points (the encoder's copy into the message and its check at once).

    src: (3 n,) float32 or float64, dst: (3 n,) float32. A point is missing when a coordinate
    is not finite as float32 (a float64 above float32's range becomes inf, so missing). The
    stores are selects, not branches.
    """
    nan = np.float32(np.nan)
    missing = 0
    for i in range(src.size // 3):
        x = np.float32(src[3 * i])
        y = np.float32(src[3 * i + 1])
        z = np.float32(src[3 * i + 2])
        finite = ((x - x) == 0) & ((y - y) == 0) & ((z - z) == 0)
        dst[3 * i] = x if finite else nan
        dst[3 * i + 1] = y if finite else nan
        dst[3 * i + 2] = z if finite else nan
        missing += not finite
    return missing
