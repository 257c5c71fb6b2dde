"""Layers of the weld (seed 001, §2.4.2, Algorithm 1).

Layer k is the eroded surface moved by (k-1) cd along the measurement frame's z (the mean
surface normal). Its boundary is its intersection with the reference surface (for layer 1, the
level where the erosion is deeper than the detection threshold, since outside the erosion the two
surfaces coincide to within the scanner noise). Odd layers take the odd paths, even layers the
even paths, so beads of successive layers interleave; the paths are clipped to the layer's
boundary into beads. Layers continue until the moved surface no longer meets the reference (the
cavity is full) or the maximum is reached: with a crater of depth D and no threshold effect this
gives ceil(D / cd) layers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from roboturb_msgs_py.budget import UNLIMITED, Budget

from .bezier import BezierNetwork
from .intersection import Intersection, Loop, intersect
from .polygon_kernel import add_crossing_parity


@dataclass
class Bead:
    path: int              # index of the path in the full set (0-based: 0 is the 1st path)
    uv: np.ndarray         # dense (u, v) of the bead, in welding order


@dataclass
class Layer:
    k: int                 # 1, 2, ...
    offset: float          # (k-1) cd, m along z
    boundary: Intersection
    beads: list[Bead] = field(default_factory=list)

    @property
    def loops(self) -> list[Loop]:
        return self.boundary.loops


def inside(loops: list[Loop], uv: np.ndarray) -> np.ndarray:
    """Points of the (u, v) plane inside the boundary (even-odd over the loops).

    uv: (n, 2); returns (n,) bool. The compiled test releases the interpreter lock, so the
    node's parameter services answer while a plan is computed.
    """
    uv = np.ascontiguousarray(uv, dtype=float).reshape(-1, 2)
    count = np.zeros(len(uv), dtype=np.int64)
    for lp in loops:
        poly = lp.poly_uv if lp.poly_uv is not None else lp.uv
        add_crossing_parity(np.ascontiguousarray(poly, dtype=float), uv, count)
    return count % 2 == 1


def layer_boundary(eroded: BezierNetwork, reference: BezierNetwork, z: np.ndarray,
                   offset: float, eps: float, seed_eps: float | None = None,
                   budget: Budget = UNLIMITED) -> Intersection:
    """Intersection of the eroded surface moved by ``offset`` along z with the reference
    (``seed_eps``, ``budget``: see :func:`roboturb_planner.intersection.intersect`).
    """
    return intersect(eroded.translated(offset * z), reference, eps, seed_eps=seed_eps,
                     budget=budget)


def clip_beads(paths: list[np.ndarray], indices: list[int], loops: list[Loop],
               min_length_uv: float, bisect_steps: int = 20) -> list[Bead]:
    """Split each selected path into beads: the runs of its points inside the boundary, the
    ends moved onto the boundary by bisection along the path (all ends at once).
    """
    runs = []
    outside_pts, inside_pts = [], []
    for k in indices:
        uv = paths[k]
        ins = inside(loops, uv)
        if not ins.any():
            continue
        idx = np.flatnonzero(ins)
        breaks = np.flatnonzero(np.diff(idx) > 1)
        starts = idx[np.concatenate([[0], breaks + 1])]
        stops = idx[np.concatenate([breaks, [len(idx) - 1]])]
        for a, b in zip(starts, stops):
            head = tail = -1
            if a > 0:
                head = len(outside_pts)
                outside_pts.append(uv[a - 1])
                inside_pts.append(uv[a])
            if b < len(uv) - 1:
                tail = len(outside_pts)
                outside_pts.append(uv[b + 1])
                inside_pts.append(uv[b])
            runs.append((k, uv[a:b + 1], head, tail))
    if outside_pts:
        lo, hi = np.array(outside_pts, float), np.array(inside_pts, float)
        for _ in range(bisect_steps):
            mid = 0.5 * (lo + hi)
            ins = inside(loops, mid)
            hi[ins] = mid[ins]
            lo[~ins] = mid[~ins]
    beads = []
    for k, seg, head, tail in runs:
        # the end on the boundary replaces a path point that is closer than half a step
        if head >= 0:
            if len(seg) > 2 and np.linalg.norm(seg[0] - hi[head]) < \
                    0.5 * np.linalg.norm(seg[1] - seg[0]):
                seg = seg[1:]
            seg = np.vstack([hi[head], seg])
        if tail >= 0:
            if len(seg) > 2 and np.linalg.norm(seg[-1] - hi[tail]) < \
                    0.5 * np.linalg.norm(seg[-1] - seg[-2]):
                seg = seg[:-1]
            seg = np.vstack([seg, hi[tail]])
        if np.linalg.norm(np.diff(seg, axis=0), axis=1).sum() >= min_length_uv:
            beads.append(Bead(k, seg))
    return beads


@dataclass
class LayerSettings:
    """How Algorithm 1 stacks the layers: the layer thickness cd (m), the smallest offset
    threshold (m), the intersection's eps and seed_eps (:func:`layer_boundary`), at most
    max_layers layers, beads shorter than min_length_uv (parameter units) dropped.
    """

    cd: float
    threshold: float
    eps: float
    max_layers: int
    min_length_uv: float
    seed_eps: float | None = None


def plan_layers(eroded: BezierNetwork, reference: BezierNetwork, z: np.ndarray,
                paths: list[np.ndarray], settings: LayerSettings,
                first_boundary: Intersection | None = None,
                budget: Budget = UNLIMITED) -> list[Layer]:
    """Algorithm 1: layer boundaries and beads until the cavity is full or max_layers
    (``budget``: :func:`layer_boundary`).
    """
    s = settings
    layers = []
    for k in range(1, s.max_layers + 1):
        budget.check(f'layer {k}')
        offset = (k - 1) * s.cd
        if k == 1 and first_boundary is not None:
            boundary = first_boundary
        else:
            boundary = layer_boundary(eroded, reference, z, max(offset, s.threshold), s.eps,
                                      s.seed_eps, budget)
        if not boundary.loops:
            break
        layer = Layer(k, offset, boundary)
        parity = 0 if k % 2 == 1 else 1            # odd layers: 1st, 3rd, ... paths
        layer.beads = clip_beads(paths, list(range(parity, len(paths), 2)), boundary.loops,
                                 s.min_length_uv)
        layers.append(layer)
    return layers
