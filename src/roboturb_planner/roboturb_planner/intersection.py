"""Surface-surface intersection of two Bézier networks by recursive subdivision (seed 001, §2.2).

Pairs of patches whose control-point boxes overlap may intersect (convex hull property,
Fig. 2.3); both are split by de Casteljau into four and the overlapping sub-pairs kept, until
the largest box diagonal is below eps. The centres of the last boxes are the intersection points;
they are then ordered into closed polylines, also expressed in the (u, v) of the first surface.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components, minimum_spanning_tree, shortest_path
from scipy.spatial import cKDTree

from roboturb_msgs_py.budget import UNLIMITED, Budget
from roboturb_msgs_py.pools import LazyPool

from .bezier import BezierNetwork
from .refine_kernel import gauss_newton
from .subdivision_kernel import subdivide_pairs

_CHILD_OFFSETS = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5], [0.5, 0.5]])


@dataclass
class Loop:
    """One closed intersection polyline: points (N, 3), parameters on surface A and B (N, 2)."""

    xyz: np.ndarray
    uv: np.ndarray
    uv_b: np.ndarray
    poly_uv: np.ndarray = None   # a decimated (u, v) polygon for inside tests (chord < eps/10)

    @property
    def closed_gap(self) -> float:
        return float(np.linalg.norm(self.xyz[0] - self.xyz[-1]))

    @property
    def max_gap(self) -> float:
        d = np.linalg.norm(np.diff(np.vstack([self.xyz, self.xyz[:1]]), axis=0), axis=1)
        return float(d.max())

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(np.vstack([self.xyz, self.xyz[:1]]), axis=0),
                                    axis=1).sum())


@dataclass
class Intersection:
    """Raw intersection points (box centres) with their (u, v) on A and B, and the loops."""

    xyz: np.ndarray
    uv_a: np.ndarray
    uv_b: np.ndarray
    loops: list[Loop] = field(default_factory=list)
    levels: int = 0
    pairs_examined: int = 0
    # the curves of points that could not be ordered into a closed loop and were left out:
    # (points, centroid xyz (3,) m), the largest first
    unclosed: list[tuple[int, np.ndarray]] = field(default_factory=list)


def _boxes(nets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Control-point boxes (K, 3) of nets (K, 4, 4, 3) (a loop over the 16 points is faster
    than a reduction over two inner axes).
    """
    flat = nets.reshape(len(nets), 16, 3)
    lo, hi = flat[:, 0].copy(), flat[:, 0].copy()
    for k in range(1, 16):
        np.minimum(lo, flat[:, k], out=lo)
        np.maximum(hi, flat[:, k], out=hi)
    return lo, hi


def _overlap(lo_a, hi_a, lo_b, hi_b) -> np.ndarray:
    # Strict on the extent of the boxes (boxes that only touch along a face are not paired: the
    # neighbours sharing that face carry the same points), but a flat box (zero thickness,
    # a planar patch) still meets a box that passes through its plane.
    strict = (lo_a < hi_b) & (lo_b < hi_a)
    flat = ((hi_a - lo_a) == 0) | ((hi_b - lo_b) == 0)
    touch = (lo_a <= hi_b) & (lo_b <= hi_a)
    return np.all(np.where(flat, touch, strict), axis=-1)


def _initial_pairs(A: BezierNetwork, B: BezierNetwork) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of patches (flat indices) whose control-point boxes overlap: candidates from a
    k-d tree of box centres (within the sum of the largest half-diagonals), then the box test.
    """
    la, ha = (x.reshape(-1, 3) for x in A.patch_boxes())
    lb, hb = (x.reshape(-1, 3) for x in B.patch_boxes())
    if not len(la) or not len(lb):
        return np.zeros(0, int), np.zeros(0, int)
    ra = 0.5 * np.linalg.norm(ha - la, axis=1).max()
    rb = 0.5 * np.linalg.norm(hb - lb, axis=1).max()
    # all close pairs in one call (query_ball_point per point stalled the node's other
    # threads for ~100 ms: it takes and drops the interpreter lock per query point)
    close = cKDTree(0.5 * (la + ha)).sparse_distance_matrix(
        cKDTree(0.5 * (lb + hb)), ra + rb, output_type='ndarray')
    order = np.lexsort((close['j'], close['i']))
    ia = close['i'][order].astype(int)
    ib = close['j'][order].astype(int)
    ok = _overlap(la[ia], ha[ia], lb[ib], hb[ib])
    return ia[ok], ib[ok]


_WORKERS = max(1, min(os.cpu_count() or 1, 8))
_CHUNK_ROOM = 100_000       # points a chunk's buffers hold at least,
_ROOM_PER_PAIR = 1024       # and per initial pair (the default plan: 34-127 at eps 0.1-0.01 mm)
_POOL = LazyPool(_WORKERS, 'planner')   # the kernels release the GIL


def _subdivide(nets_a, uv_a, nets_b, uv_b, ia, ib, eps, limits, budget):
    """subdivide_pairs over the initial pairs in chunks on every core (the kernel releases
    the interpreter lock); the chunks' points joined in the pairs' order, so the result is
    the serial one exactly. ``limits`` = (max_points, max_levels); the budget is checked
    before each chunk. Returns (xyz, uv_a, uv_b, n, examined), n = -1 past max_points.
    """
    max_points, max_levels = limits
    if _WORKERS == 1 or len(ia) < 64:
        return subdivide_pairs(nets_a, uv_a, nets_b, uv_b, ia, ib, eps, max_points, max_levels)
    chunks = np.array_split(np.arange(len(ia)), 4 * _WORKERS)
    # each chunk's buffers sized for it (the whole bound in every one would map gigabytes);
    # a chunk that overflows is done again with the whole bound
    room = max(_CHUNK_ROOM, _ROOM_PER_PAIR * max(len(c) for c in chunks))

    def run(c, limit):
        budget.check('the intersection\'s subdivision')
        return subdivide_pairs(nets_a, uv_a, nets_b, uv_b, ia[c], ib[c], eps, limit, max_levels)
    parts = list(_POOL.get().map(lambda c: run(c, min(room, max_points)), chunks))
    parts = [p if p[3] >= 0 or room >= max_points else run(c, max_points)
             for p, c in zip(parts, chunks)]
    counts = [p[3] for p in parts]
    examined = sum(p[4] for p in parts)
    if min(counts) < 0 or sum(counts) > max_points:
        return None, None, None, -1, examined
    join = [np.concatenate([p[k][:m] for p, m in zip(parts, counts)]) for k in range(3)]
    return join[0], join[1], join[2], sum(counts), examined


MAX_POINTS_PER_SPAN = 400     # intersection points per eps of A's bounding-box diagonal
MAX_POINTS = 4_000_000


def max_points_for(A: BezierNetwork, eps: float) -> int:
    """The most intersection points a subdivision of A to ``eps`` may give: MAX_POINTS_PER_SPAN
    per eps of A's diagonal (a curve across A in a band of boxes; the default crater's layers
    give 120 000-150 000 at eps 0.1 mm, 40 per eps), between 100 000 and MAX_POINTS. Its
    buffers (56 bytes a point) are bounded with it.
    """
    pts = A.nets.reshape(-1, 3)
    span = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
    return int(min(MAX_POINTS, max(100_000, MAX_POINTS_PER_SPAN * span / eps)))


def intersect(A: BezierNetwork, B: BezierNetwork, eps: float, max_levels: int = 24,
              max_points: int | None = None, refine: bool = True,
              seed_eps: float | None = None, budget: Budget = UNLIMITED) -> Intersection:
    """Intersection points of A and B to within eps (largest final box diagonal < eps).

    ``max_points`` (default :func:`max_points_for`) bounds the work and memory: beyond it the
    intersection fails; ``budget`` is checked between chunks of the subdivision.

    The box centres are then (``refine``) moved onto the intersection curve by a few
    minimum-norm Gauss-Newton steps on A(u1, v1) = B(u2, v2): where the surfaces meet at a
    shallow angle the boxes below eps form a band across the curve, and the refined points lie
    on it (much closer than eps) so they can be ordered into a thin polyline.

    ``seed_eps`` > eps: the boxes are subdivided to seed_eps only and the loops found there
    are followed to eps (:func:`densify_loops`: points inserted along each loop until no step
    exceeds eps, every point then put on both surfaces by Gauss-Newton). Much faster for a
    small eps, and more accurate (no cell averaging); loops shorter than about 8 seed_eps are
    not found (the raw points are the seed level's).
    """
    if not (np.isfinite(eps) and eps > 0):
        raise ValueError(f'eps must be positive, got {eps}')
    if seed_eps is not None and seed_eps > eps:
        if not np.isfinite(seed_eps):
            raise ValueError(f'seed_eps must be finite, got {seed_eps}')
        seeds = intersect(A, B, seed_eps, max_levels, max_points, True, budget=budget)
        budget.check('the intersection\'s loops')
        seeds.loops = densify_loops(A, B, seeds.loops, eps)
        return seeds
    if max_points is None:
        max_points = max_points_for(A, eps)
    ia, ib = _initial_pairs(A, B)
    na, nb = A.cols - 1, B.cols - 1
    idx_a = np.arange((A.rows - 1) * na)
    idx_b = np.arange((B.rows - 1) * nb)
    uv_a = np.column_stack([idx_a % na, idx_a // na]).astype(float)
    uv_b = np.column_stack([idx_b % nb, idx_b // nb]).astype(float)
    xyz, ua, ub, n, examined = _subdivide(
        np.ascontiguousarray(A.nets.reshape(-1, 4, 4, 3)), uv_a,
        np.ascontiguousarray(B.nets.reshape(-1, 4, 4, 3)), uv_b, ia.astype(np.int64),
        ib.astype(np.int64), float(eps), (int(max_points), int(max_levels)), budget)
    if n < 0:
        raise RuntimeError(f'intersection: more than {max_points} points, the bound for '
                           f'surfaces of this size at eps {eps:g} m (eps too small, or a grid '
                           'too rough or noisy for it?)')
    xyz, ua, ub = xyz[:n].copy(), ua[:n].copy(), ub[:n].copy()
    raw = Intersection(xyz, ua, ub, levels=max_levels, pairs_examined=int(examined))
    budget.check('the intersection\'s refinement')
    if refine and n:
        # one point per eps-sized cell is enough to follow the curve
        _, keep = np.unique(_cell_keys(xyz, eps), return_index=True)
        xyz, ua, ub = refine_points(A, B, ua[keep], ub[keep], xyz[keep], eps)
    raw.loops = order_loops(xyz, ua, ub, eps, unclosed=raw.unclosed)
    return raw


def refine_points(A: BezierNetwork, B: BezierNetwork, ua: np.ndarray, ub: np.ndarray,
                  xyz: np.ndarray, eps: float, steps: int = 3):
    """Gauss-Newton onto A(ua) = B(ub) with the minimum-norm step (the 3 x 4 system
    [A_u A_v -B_u -B_v] d = B - A; compiled: refine_kernel.gauss_newton, on every core);
    points that move more than a patch are dropped.
    """
    ua0, ub0 = np.asarray(ua), np.asarray(ub)       # the starts (the steps work on copies)
    ua = np.array(ua0, dtype=float, order='C')
    ub = np.array(ub0, dtype=float, order='C')
    nets_a, nets_b = np.ascontiguousarray(A.nets), np.ascontiguousarray(B.nets)
    pa, pb = np.empty((len(ua), 3)), np.empty((len(ua), 3))
    # slices of C-contiguous rows are views: each chunk refines its own rows in place
    bounds = np.linspace(0, len(ua), (1 if len(ua) < 4096 else _WORKERS) + 1).astype(int)

    def run(k: int) -> None:
        rows = slice(bounds[k], bounds[k + 1])
        gauss_newton(nets_a, nets_b, ua[rows], ub[rows], steps, pa[rows], pb[rows])
    if len(bounds) == 2:
        run(0)
    else:
        list(_POOL.get().map(run, range(len(bounds) - 1)))
    umax_a, vmax_a = A.domain()
    ok = (np.linalg.norm(pa - pb, axis=1) < 0.01 * eps) \
        & (np.abs(ua - ua0).max(axis=1) < 1.0) & (np.abs(ub - ub0).max(axis=1) < 1.0) \
        & (ua[:, 0] >= 0) & (ua[:, 0] <= umax_a) & (ua[:, 1] >= 0) & (ua[:, 1] <= vmax_a)
    return 0.5 * (pa + pb)[ok], ua[ok], ub[ok]


def densify_loops(A: BezierNetwork, B: BezierNetwork, loops: list[Loop], eps: float,
                  steps: int = 3) -> list[Loop]:
    """Each closed loop with points inserted (linearly in both surfaces' parameters) wherever
    a step is longer than eps, then every point moved onto A(ua) = B(ub) by :func:`refine_points`
    (points that do not converge are dropped). The loops' order along the curve is kept.
    """
    out = []
    for lp in loops:
        nxt = np.roll(np.arange(len(lp.xyz)), -1)
        gaps = np.linalg.norm(lp.xyz[nxt] - lp.xyz, axis=1)
        parts = np.maximum(np.ceil(gaps / (0.9 * eps)).astype(np.int64), 1)
        start = np.repeat(np.arange(len(lp.xyz)), parts)
        frac = (np.arange(parts.sum()) - np.repeat(np.cumsum(parts) - parts, parts)) \
            / np.repeat(parts, parts)
        ua = lp.uv[start] + frac[:, None] * (lp.uv[nxt][start] - lp.uv[start])
        ub = lp.uv_b[start] + frac[:, None] * (lp.uv_b[nxt][start] - lp.uv_b[start])
        xyz, ua, ub = refine_points(A, B, ua, ub, None, eps, steps)
        if len(xyz) >= 8:
            out.append(Loop(xyz, ua, ub, _decimate(xyz, ua, eps / 10)))
    out.sort(key=lambda lp: -lp.length)
    return out


def order_loops(xyz: np.ndarray, uv_a: np.ndarray, uv_b: np.ndarray, eps: float,
                min_points: int = 8, unclosed: list | None = None) -> list[Loop]:
    """Order intersection points into closed polylines.

    Points are thinned to one per eps-sized cell and split into connected components (points
    closer than 3 eps). Each component is ordered by its angle about its centroid in the (u, v)
    plane of surface A (a star-shaped loop, as a crater's level contours are); a component that
    this does not order into a closed polyline with steps <= 3 eps is ordered along the longest
    path of its minimum spanning tree instead (:func:`_tree_order`). Components with fewer than
    ``min_points`` points are dropped; one that neither method closes is left out and, with
    ``unclosed``, appended to it as (points, centroid).
    """
    if len(xyz) == 0:
        return []
    _, inverse = np.unique(_cell_keys(xyz, eps), return_inverse=True)
    inverse = inverse.reshape(-1)
    cnt = np.bincount(inverse).astype(float)[:, None]
    P = np.column_stack([np.bincount(inverse, w) for w in xyz.T]) / cnt
    UA = np.column_stack([np.bincount(inverse, w) for w in uv_a.T]) / cnt
    UB = np.column_stack([np.bincount(inverse, w) for w in uv_b.T]) / cnt
    r = 3.0 * eps
    tree = cKDTree(P)
    pairs = tree.query_pairs(r, output_type='ndarray')
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(P),) * 2)
    ncomp, label = connected_components(graph, directed=False)
    loops = []
    for c in range(ncomp):
        idx = np.flatnonzero(label == c)
        if idx.size < min_points:
            continue
        order = _angular_order(UA[idx])
        if order is None or not _closed(P[idx[order]], r):
            order = _tree_order(P[idx], r)
            if order is None:
                if unclosed is not None:
                    unclosed.append((int(idx.size), P[idx].mean(axis=0)))
                continue
        k = idx[order]
        loops.append(Loop(P[k], UA[k], UB[k], _decimate(P[k], UA[k], eps / 10)))
    loops.sort(key=lambda lp: -lp.length)
    if unclosed is not None:
        unclosed.sort(key=lambda c: -c[0])
    return loops


def _cell_keys(xyz: np.ndarray, size: float) -> np.ndarray:
    """One int64 key per size-cube cell (for fast 1-D unique)."""
    c = np.floor(xyz / size).astype(np.int64)
    c -= c.min(axis=0)
    span = c.max(axis=0) + 1
    return (c[:, 0] * span[1] + c[:, 1]) * span[2] + c[:, 2]


def _decimate(P: np.ndarray, uv: np.ndarray, tol: float) -> np.ndarray:
    """Every k-th point of a closed polyline, k as large as keeps each dropped point within tol
    of the chord (checked), for fast point-in-polygon tests.
    """
    n = len(P)
    for k in (32, 16, 8, 4, 2):
        if n < 4 * k:
            continue
        idx = np.arange(0, n, k)
        a, b = P[idx], P[np.roll(idx, -1)]
        worst = 0.0
        for off in range(1, k):
            q = P[(idx + off) % n]
            ab = b - a
            t = np.clip(np.sum((q - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1),
                                                                 1e-30), 0, 1)
            worst = max(worst, float(np.linalg.norm(a + t[:, None] * ab - q, axis=1).max()))
        if worst <= tol:
            return uv[idx]
    return uv


def _closed(P: np.ndarray, r: float) -> bool:
    steps = np.linalg.norm(np.diff(np.vstack([P, P[:1]]), axis=0), axis=1)
    return bool(steps.max() <= r)


def _angular_order(uv: np.ndarray):
    d = uv - uv.mean(axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    return np.argsort(ang, kind='stable')


def _tree_order(P: np.ndarray, r: float):
    """Points of a closed curve (M, 3) in their order along it: the longest path of their
    minimum spanning tree over the pairs closer than r, which runs once round the curve where
    a walk from neighbour to neighbour strays across a pinch of it (two parts of the curve
    closer than r); points beside the path are left out. None unless the path closes (steps
    <= r) through at least half the points.
    """
    pairs = cKDTree(P).query_pairs(r, output_type='ndarray')
    if len(pairs) == 0:
        return None
    # coincident points would be no edge at all in a sparse matrix
    w = np.maximum(np.linalg.norm(P[pairs[:, 0]] - P[pairs[:, 1]], axis=1), 1e-9 * r)
    tree = minimum_spanning_tree(coo_matrix((w, (pairs[:, 0], pairs[:, 1])),
                                            shape=(len(P),) * 2))
    tree = tree + tree.T

    def farthest(start: int):
        dist, pred = shortest_path(tree, indices=start, directed=False,
                                   return_predecessors=True)
        return int(np.argmax(np.where(np.isfinite(dist), dist, -1.0))), pred
    a, _ = farthest(0)
    b, pred = farthest(a)
    order = [b]
    while order[-1] != a:
        order.append(int(pred[order[-1]]))
    order = np.array(order)
    return order if _closed(P[order], r) and len(order) >= 0.5 * len(P) else None
