"""Does a measured surface fit the cell? Extent, distance and spacing of a grid or cloud checked
against the Roboturb's cell before any work on it, with the likely cause of a misfit (a
scanner's export in millimetres or micrometres is the common one). No ROS imports.

A grid in the wrong unit is not malformed, only a thousand times too large, and planning it ran
for minutes and gigabytes before a point count stopped it; this check takes milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

_UNITS = ((1e3, 'millimetres'), (1e6, 'micrometres'))
_SAMPLES = 100_000        # neighbour distances the spacing's median is taken over


@dataclass(frozen=True)
class CellScale:
    """What a measured blade region in the cell can be (metres, in roboturb_base).

    The arm's rail and reach cover about a metre; a scan region is a few tens of centimetres.
    """

    min_extent: float = 0.005       # the diagonal of the region's bounding box
    max_extent: float = 2.0
    max_distance: float = 5.0       # of the region's bounding box from the base frame's origin
    min_spacing: float = 2e-5       # between neighbouring grid points (median)
    max_spacing: float = 0.05


CELL = CellScale()


def _fits(extent: float, distance: float, spacing: Optional[float], cell: CellScale) -> bool:
    ok = cell.min_extent <= extent <= cell.max_extent and distance <= cell.max_distance
    return ok and (spacing is None or cell.min_spacing <= spacing <= cell.max_spacing)


def scale_refusal(points: np.ndarray, what: str, cell: CellScale = CELL) -> Optional[str]:
    """The reason a grid (rows, cols, 3) or cloud (N, 3) in metres does not fit the cell, or
    None. The reason gives the extent, farthest distance and (grids) spacing, and the unit the
    numbers would fit in, when one does ("is it in millimetres? grids are in metres").
    """
    P = np.asarray(points)
    flat = P.reshape(-1, 3)
    with np.errstate(invalid='ignore'):
        lo, hi = np.fmin.reduce(flat, axis=0), np.fmax.reduce(flat, axis=0)   # NaN skipped
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        return f'{what}: no finite point'
    lo, hi = lo.astype(float), hi.astype(float)
    extent = float(np.linalg.norm(hi - lo))
    distance = float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))
    spacing = _grid_spacing(P) if P.ndim == 3 else None
    if _fits(extent, distance, spacing, cell):
        return None
    size = ' x '.join(f'{s:.3g}' for s in hi - lo)
    facts = [f'extent {size} m (diagonal {extent:.3g} m; {cell.min_extent:g} to '
             f'{cell.max_extent:g} m in the cell)']
    if distance > cell.max_distance:
        facts.append(f'reaching {distance:.3g} m from roboturb_base (at most '
                     f'{cell.max_distance:g} m)')
    if spacing is not None and not cell.min_spacing <= spacing <= cell.max_spacing:
        facts.append(f'spacing {spacing:.3g} m (between {cell.min_spacing:g} and '
                     f'{cell.max_spacing:g} m)')
    hint = 'it does not fit the cell'
    for factor, unit in _UNITS:
        if _fits(extent / factor, distance / factor,
                 None if spacing is None else spacing / factor, cell):
            hint = f'is it in {unit}? {what}s are in metres'
            break
    return f'{what}: {"; ".join(facts)}: {hint}'


def _grid_spacing(P: np.ndarray) -> Optional[float]:
    """The median distance between neighbouring points of a grid (rows, cols, 3), over up to
    _SAMPLES pairs of evenly spread rows and columns.
    """
    m, n = P.shape[:2]
    stride = max(1, (2 * m * n) // _SAMPLES)
    across_cols = np.diff(P[::stride], axis=1)          # every stride-th row's neighbours
    across_rows = np.diff(P[:, ::stride], axis=0)       # every stride-th column's
    steps = [np.linalg.norm(d, axis=2).ravel() for d in (across_cols, across_rows)]
    d = np.concatenate(steps) if steps else np.zeros(0)
    d = d[np.isfinite(d)]
    return float(np.median(d)) if d.size else None
