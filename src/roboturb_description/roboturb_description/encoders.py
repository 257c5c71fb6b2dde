"""Encoders of the Roboturb: quantization of joint values to counts (seed 001, §7). No ROS."""

from __future__ import annotations

import numpy as np


def quantize(q: np.ndarray, counts_per_unit: np.ndarray) -> np.ndarray:
    """Joint values (..., n) as the encoders read them: rounded to the nearest count.

    counts_per_unit (n,): count/m or count/rad; a joint with counts <= 0 is passed through.
    Same rule as :func:`roboturb_description.kernels.quantize`.
    """
    q = np.asarray(q, dtype=float)
    c = np.asarray(counts_per_unit, dtype=float)
    safe = np.where(c > 0, c, 1.0)
    return np.where(c > 0, np.floor(q * safe + 0.5) / safe, q)

