"""Validation of a measured grid and filling of isolated holes (bad input gets a clear error)."""

from __future__ import annotations

from typing import Optional

import numpy as np
from scipy import ndimage


class PlanError(ValueError):
    """The grid or a parameter cannot be planned; the message names what and where."""


def _span(idx: np.ndarray) -> str:
    lo, hi = int(idx.min()), int(idx.max())
    return f'{lo}' if lo == hi else f'{lo}-{hi}'


def check_and_fill(P: np.ndarray, max_hole_fraction: float = 0.05, max_hole_points: int = 9
                   ) -> tuple[np.ndarray, list[str]]:
    """The grid with isolated NaN holes filled (harmonic interpolation), and warnings.

    Raises PlanError for: fewer than 4 x 4 points, a NaN on the border, holes over
    ``max_hole_fraction`` of the points or a hole of more than ``max_hole_points`` points, a
    folded grid (neighbouring rows or columns crossing) or degenerate cells.
    """
    P = np.asarray(P, dtype=float)
    if P.ndim != 3 or P.shape[2] != 3:
        raise PlanError(f'grid must have shape (rows, cols, 3), got {P.shape}')
    m, n = P.shape[:2]
    if m < 4 or n < 4:
        raise PlanError(f'grid has {m} x {n} points; at least 4 x 4 are needed')
    warnings = []
    bad = ~np.isfinite(P).all(axis=2)
    if bad.any():
        border = np.zeros_like(bad)
        border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
        if (bad & border).any():
            r, c = np.nonzero(bad & border)
            raise PlanError(f'NaN on the grid border at rows {_span(r)}, columns {_span(c)} '
                            f'({int((bad & border).sum())} points): the border defines the '
                            'reference surface and cannot be filled')
        frac = bad.mean()
        labels, nh = ndimage.label(bad)
        sizes = ndimage.sum(bad, labels, range(1, nh + 1))
        if frac > max_hole_fraction:
            r, c = np.nonzero(bad)
            raise PlanError(f'{int(bad.sum())} missing points ({100 * frac:.1f} %, above '
                            f'{100 * max_hole_fraction:.0f} %) in rows {_span(r)}, '
                            f'columns {_span(c)}')
        big = np.flatnonzero(sizes > max_hole_points)
        if big.size:
            r, c = np.nonzero(labels == big[0] + 1)
            raise PlanError(f'hole of {int(sizes[big[0]])} missing points (more than '
                            f'{max_hole_points}) at rows {_span(r)}, columns {_span(c)}')
        P = P.copy()
        P[bad] = 0.0
        # harmonic fill: average of the 4 neighbours, iterated on the hole points only
        for _ in range(400):
            avg = 0.25 * (np.roll(P, 1, 0) + np.roll(P, -1, 0) + np.roll(P, 1, 1)
                          + np.roll(P, -1, 1))
            P[bad] = avg[bad]
        warnings.append(f'filled {int(bad.sum())} missing points in {nh} hole(s)')
    # folding: the normal of every cell must point to the same side as the mean normal
    a = P[1:, 1:] - P[:-1, :-1]
    b = P[1:, :-1] - P[:-1, 1:]
    cn = np.cross(a, b)
    area = np.linalg.norm(cn, axis=2)
    mean = cn.reshape(-1, 3).sum(axis=0)
    if np.linalg.norm(mean) == 0:
        raise PlanError('degenerate grid: the cells have no common orientation')
    side = cn @ (mean / np.linalg.norm(mean))
    folded = (side <= 0.05 * area) | (area <= 1e-12 * np.max(area))
    if folded.any():
        r, c = np.nonzero(folded)
        raise PlanError(f'folded grid: {int(folded.sum())} cells between rows {int(r.min())}-'
                        f'{int(r.max()) + 1} and columns {int(c.min())}-{int(c.max()) + 1} are '
                        'turned over or degenerate (rows or columns cross)')
    return P, warnings


def border_erosion(P: np.ndarray, threshold: float) -> Optional[str]:
    """A warning when the grid's border dips below a smooth surface by more than ``threshold``.

    The reference surface is built from the border (Coons, §2.2), so a crater that reaches the
    border makes the reference itself eroded and the region too shallow. The border points are
    compared with a least-squares cubic in the grid's mean plane (a sound blade over a scan
    region is smooth to far better than a crater's depth). None when the border looks sound.
    """
    m, n = P.shape[:2]
    ring = np.concatenate([P[0], P[-1], P[1:-1, 0], P[1:-1, -1]])
    ring = ring[np.isfinite(ring).all(axis=1)]
    if len(ring) < 20:
        return None
    c = ring.mean(axis=0)
    _, _, vt = np.linalg.svd(ring - c, full_matrices=False)
    local = (ring - c) @ vt.T
    x, y = (local[:, k] / max(np.ptp(local[:, k]), 1e-12) for k in range(2))
    z = local[:, 2]
    A = np.column_stack([x ** i * y ** j for i in range(4) for j in range(4 - i)])
    coef, *_ = np.linalg.lstsq(A, z, rcond=None)
    dev = np.abs(z - A @ coef)
    worst = float(dev.max())
    if worst <= threshold:
        return None
    return (f'the grid border deviates up to {worst * 1e3:.2f} mm from a smooth surface: the '
            'erosion may reach the edge of the scan, where the reference surface is built '
            f'(Coons, from the border); the region and layers may be too shallow. Scan a region '
            f'that surrounds the crater ({m} x {n} grid)')
