"""Scallop-height parallel paths on a Bézier surface (seed 001, §2.3-2.5).

A path is a dense polyline in the (u, v) parameter plane. From a reference path (an
iso-parametric curve), each next path is offset by the lateral step g (eq. 2.5) along the surface
normal section perpendicular to the path, using (du, dv) of eq. 2.8-2.9; the point is then put
back at exactly distance g from its origin (a scale of (du, dv) found by a few fixed-point
steps). Loops (§2.5) are cut as soon as a new segment crosses an earlier one in (u, v).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.ndimage import gaussian_filter1d

from roboturb_msgs_py.budget import UNLIMITED, Budget

from .bezier import BezierNetwork
from .geometry import chord_step, lateral_step, normal_curvature, parallel_offset


@dataclass
class PathSettings:
    """dc_path: nominal spacing between neighbouring paths (dc/2 for interleaved layers), m;
    w: torch distance, m; dense_step: spacing of the dense polylines, m.
    """

    dc_path: float
    w: float
    dense_step: float = 0.001
    max_paths: int = 400
    remove_loops: bool = True
    curvature_window: float = 0.01   # m: R* of eq. 2.5 is taken at the bead's scale
    smooth_window: float = 0.003     # m: each new path is smoothed before the next offset


def oriented_normals(d, outward: np.ndarray) -> np.ndarray:
    """Unit normals flipped to the side of ``outward`` (towards the torch and the scanner)."""
    n = d.normal
    sign = np.sign(n @ outward)
    sign[sign == 0] = 1.0
    return n * sign[:, None]


def path_tangent(uv: np.ndarray) -> np.ndarray:
    """(u', v') per point by differences along the polyline (per index)."""
    return np.gradient(uv, axis=0) if len(uv) > 1 else np.zeros_like(uv)


def resample(S: BezierNetwork, uv: np.ndarray, step: float) -> np.ndarray:
    """The polyline re-spaced to about ``step`` m of 3D arc length (linear in (u, v))."""
    if len(uv) < 2:
        return uv
    P = S.points(uv[:, 0], uv[:, 1])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    if s[-1] <= 0:
        return uv[:1]
    n = max(2, int(np.ceil(s[-1] / step)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, uv[:, 0]), np.interp(t, s, uv[:, 1])])


def _segments_cross(p1, p2, q1, q2) -> np.ndarray:
    """Proper crossing of segments p1p2 and q1q2 (broadcast arrays (..., 2))."""
    def orient(a, b, c):
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - \
            (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])
    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return (d1 * d2 < 0) & (d3 * d4 < 0)


def find_self_crossing(uv: np.ndarray) -> tuple[int, int] | None:
    """First (j, i): segment i (uv[i-1] -> uv[i]) crossing an earlier segment j (uv[j] ->
    uv[j+1], j < i - 2) in the (u, v) plane; None if the polyline does not cross itself.
    """
    n = len(uv)
    if n < 4:
        return None
    d = np.diff(uv, axis=0)
    if (d[:, 0] > 0).all() or (d[:, 0] < 0).all() or (d[:, 1] > 0).all() or (d[:, 1] < 0).all():
        return None          # monotone in u or in v: it cannot cross itself
    a, b = uv[:-1], uv[1:]
    X = _segments_cross(a[:, None], b[:, None], a[None], b[None])   # (seg, seg)
    seg = np.arange(n - 1)
    X &= seg[None, :] < seg[:, None] - 1                             # earlier, not adjacent
    rows = np.flatnonzero(X.any(axis=1))
    if rows.size == 0:
        return None
    i_seg = int(rows[0])
    j = int(np.flatnonzero(X[i_seg])[0])
    return j, i_seg + 1


def remove_loops(uv: np.ndarray, removed: Optional[list] = None) -> tuple[np.ndarray, int]:
    """Cut every loop (§2.5): when segment (i-1, i) crosses an earlier segment (j, j+1), the
    points j+1 .. i-1 are removed (appended to ``removed`` if given, Fig. 2.26). Returns the
    polyline and the number of loops cut.
    """
    cut = 0
    while True:
        hit = find_self_crossing(uv)
        if hit is None:
            return uv, cut
        j, i = hit
        if removed is not None:
            removed.append(uv[j + 1:i].copy())
        uv = np.vstack([uv[:j + 1], uv[i:]])
        cut += 1


def iso_path(S: BezierNetwork, along: str, at: float, step: float) -> np.ndarray:
    """Iso-parametric curve (u varying at v = at, or v varying at u = at), dense in 3D."""
    umax, vmax = S.domain()
    if along == 'u':
        uv = np.column_stack([np.linspace(0, umax, int(umax * 20) + 1),
                              np.full(int(umax * 20) + 1, at)])
    else:
        uv = np.column_stack([np.full(int(vmax * 20) + 1, at),
                              np.linspace(0, vmax, int(vmax * 20) + 1)])
    return resample(S, uv, step)


def offset_path(S: BezierNetwork, uv: np.ndarray, settings: PathSettings, outward: np.ndarray,
                side: float) -> tuple[np.ndarray, np.ndarray]:
    """The next parallel path and the lateral step g used at each source point."""
    d = S.evaluate(uv[:, 0], uv[:, 1])
    n = oriented_normals(d, outward)
    tan = path_tangent(uv)
    du1, dv1 = parallel_offset(d, tan[:, 0], tan[:, 1], np.ones(len(uv)), side)
    k = normal_curvature(d, n, du1, dv1)
    # Pits and scanner noise give curvature at the millimetre scale that is not the blade's:
    # R* is the curvature averaged along the path over the bead's scale.
    if settings.curvature_window > 0 and len(k) > 3:
        k = gaussian_filter1d(k, settings.curvature_window / settings.dense_step / 2,
                              mode='nearest')
    # R* = 1/k with k = II/I taken with the normal towards the torch: R* > 0 where the surface
    # bends towards the torch (the seed's "convex" case, Fig. 2.11). Then eq. 2.5 is the
    # geometry of torch tips a distance w above the surface: their circle has radius R* - w,
    # so tips dc apart need surface points (R* + w)/R* dc apart (to first order in w/R*).
    with np.errstate(divide='ignore'):
        R = np.where(np.abs(k) < 1e-9, np.inf, 1.0 / k)
    g = lateral_step(settings.dc_path, settings.w, R)
    du, dv = du1 * g, dv1 * g
    lam = np.ones(len(uv))
    for _ in range(4):   # put the point back at distance g along the same (du, dv) direction
        q = S.points(uv[:, 0] + lam * du, uv[:, 1] + lam * dv)
        dist = np.linalg.norm(q - d.S, axis=1)
        lam = np.clip(lam * g / np.maximum(dist, 1e-15), 0.0, 2.0)
    out = uv + lam[:, None] * np.column_stack([du, dv])
    return out, g


def parallel_paths(S: BezierNetwork, reference: np.ndarray, settings: PathSettings,
                   outward: np.ndarray, side: float, removed: Optional[list] = None,
                   budget: Budget = UNLIMITED) -> tuple[list[np.ndarray], int]:
    """The reference and its successive parallel paths across the surface, each clipped to the
    parameter domain; stops when a path leaves the domain. Returns (paths, loops cut); the
    points cut out of loops are appended to ``removed`` if given; ``budget`` is checked before
    each path.
    """
    umax, vmax = S.domain()
    paths = [reference]
    loops = 0
    cur = reference
    for k in range(settings.max_paths):
        budget.check(f'path {k + 2}')
        nxt, _ = offset_path(S, cur, settings, outward, side)
        inside = (nxt[:, 0] >= 0) & (nxt[:, 0] <= umax) & (nxt[:, 1] >= 0) & (nxt[:, 1] <= vmax)
        nxt = _longest_run(nxt, inside)
        if len(nxt) < 4:
            break
        if settings.remove_loops:
            nxt, cut = remove_loops(nxt, removed)
            loops += cut
        nxt = resample(S, nxt, settings.dense_step)
        if settings.smooth_window > 0 and len(nxt) > 5:
            # offsets amplify small wiggles of the previous path (the loops of §2.5); a light
            # smoothing along the path keeps them from growing from path to path
            sig = settings.smooth_window / settings.dense_step / 2
            sm = gaussian_filter1d(nxt, sig, axis=0, mode='nearest')
            sm[0], sm[-1] = nxt[0], nxt[-1]
            nxt = sm
        paths.append(nxt)
        cur = nxt
    return paths, loops


def _longest_run(uv: np.ndarray, mask: np.ndarray) -> np.ndarray:
    if not mask.any():
        return uv[:0]
    idx = np.flatnonzero(mask)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks + 1, [len(idx)]])
    k = int(np.argmax(stops - starts))
    return uv[idx[starts[k]]:idx[stops[k] - 1] + 1]


def chord_samples(S: BezierNetwork, uv: np.ndarray, delta: float, max_step: float,
                  outward: np.ndarray) -> np.ndarray:
    """Sample a dense polyline with the chord rule (eq. 2.1): indices (fractional, as (u, v)
    points) so that the curve deviates from each chord by at most delta. The radius of
    curvature is the smaller of the normal-section one (eq. 2.3) and the space curve's.
    """
    if len(uv) < 3:
        return uv
    d = S.evaluate(uv[:, 0], uv[:, 1])
    tan = path_tangent(uv)
    r1 = d.Su * tan[:, :1] + d.Sv * tan[:, 1:]
    speed = np.linalg.norm(r1, axis=1)
    n = oriented_normals(d, outward)
    kn = np.abs(normal_curvature(d, n, tan[:, 0], tan[:, 1]))
    r2 = np.gradient(r1, axis=0)
    k3 = np.linalg.norm(np.cross(r1, r2), axis=1) / np.maximum(speed, 1e-15) ** 3
    k = np.maximum(kn, k3)
    # the curvature is taken at the worse of the two ends of a step
    k = np.maximum(k, np.maximum(np.roll(k, 1), np.roll(k, -1)))
    with np.errstate(divide='ignore'):
        rho = np.where(k > 1e-12, 1.0 / k, np.inf)
    dt = np.minimum(chord_step(speed, rho, delta), max_step / np.maximum(speed, 1e-15))
    dt = np.where(np.isfinite(dt), dt, max_step / np.maximum(speed, 1e-15))
    cap = max_step / np.maximum(speed, 1e-15)
    ts = [0.0]
    last = len(uv) - 1
    while ts[-1] < last:
        i = min(int(round(ts[-1])), last)
        step = max(float(dt[i]), 1e-3)
        # re-check with the largest curvature the step covers
        j = min(int(np.ceil(ts[-1] + step)), last)
        kmax = float(k[i:j + 1].max())
        if kmax > 1e-12:
            step = min(step, max(float(chord_step(speed[i], 1.0 / kmax, delta)), 1e-3))
        step = min(step, float(cap[i]))
        ts.append(min(ts[-1] + step, float(last)))
    t = np.array(ts)
    idx = np.arange(len(uv))
    out = np.column_stack([np.interp(t, idx, uv[:, 0]), np.interp(t, idx, uv[:, 1])])
    if len(t) > 2:
        P = S.points(out[-3:, 0], out[-3:, 1])
        if np.linalg.norm(P[2] - P[1]) < 0.3 * np.linalg.norm(P[1] - P[0]):
            # no sliver of a step at the end: the last interior sample moves back, halfway
            out = np.vstack([out[:-2], 0.5 * (out[-3] + out[-1]), out[-1:]])
    return out
