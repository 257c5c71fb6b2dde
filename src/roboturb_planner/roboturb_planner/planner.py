"""The weld planner: measured grid -> surfaces -> erosion boundary -> paths -> layers -> plan
(seed 001, chapter 2, Algorithm 1, §7.2), with quality figures. No ROS imports."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Optional

import numpy as np
from scipy.spatial import cKDTree

from .bezier import BezierNetwork
from .coons import reference_surface
from .grid_check import PlanError, check_and_fill
from .intersection import Intersection
from .layers import Layer, inside, layer_boundary, plan_layers
from .paths import PathSettings, iso_path, oriented_normals, parallel_paths
from .weld_plan import (KIND_WELD, PLAN_DTYPE, TimingSettings, contour_samples, layer_samples)


@dataclass
class WeldParameters:
    """Every parameter of the planner, with defaults (seed 001, §2.4.2 and §7.2)."""

    dc: float = 0.006               # m, distance between beads of a layer
    cd: float = 0.003               # m, layer height
    w: float = 0.003                # m, electrode tip to surface (eq. 2.5): the bead height
    delta: float = 1e-4             # m, chord tolerance (eq. 2.1)
    eps: float = 1e-4               # m, intersection tolerance (largest box diagonal)
    weld_speed: float = 0.025       # m/s
    return_speed: float = 0.05      # m/s
    transit_speed: float = 0.05     # m/s
    contour_speed: float = 0.02     # m/s
    max_layers: int = 20
    path_direction: str = 'auto'    # 'auto' (the region's long direction), 'u' or 'v'
    erosion_threshold: float = 5e-4  # m: deeper than this below the reference is erosion
    lead_in: float = 2.0            # s before a layer's first sample
    dwell: float = 0.5              # s at each segment change
    max_step: float = 0.004         # m, longest step along a path (IK and driver sampling)
    dense_step: float = 0.001       # m, spacing of the dense path polylines
    outward: tuple = (0.0, 0.0, 1.0)  # the side the torch and the scanner are on
    max_hole_fraction: float = 0.05
    max_hole_points: int = 9

    def validate(self) -> None:
        positive = ['dc', 'cd', 'w', 'delta', 'eps', 'weld_speed', 'return_speed',
                    'transit_speed', 'contour_speed', 'max_step', 'dense_step']
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise PlanError(f'parameter {name} must be a positive finite number, got {v}')
        for name in ('erosion_threshold', 'lead_in', 'dwell'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise PlanError(f'parameter {name} must be >= 0 and finite, got {v}')
        if not (1 <= int(self.max_layers) <= 1000):
            raise PlanError(f'parameter max_layers must be in 1..1000, got {self.max_layers}')
        if self.path_direction not in ('auto', 'u', 'v'):
            raise PlanError(f"parameter path_direction must be 'auto', 'u' or 'v', got "
                            f'{self.path_direction!r}')
        if self.delta >= self.dc:
            raise PlanError(f'parameter delta ({self.delta}) must be smaller than dc ({self.dc})')
        o = np.asarray(self.outward, dtype=float)
        if o.shape != (3,) or not np.all(np.isfinite(o)) or np.linalg.norm(o) == 0:
            raise PlanError(f'parameter outward must be a non-zero 3-vector, got {self.outward}')

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> 'WeldParameters':
        names = {f.name for f in fields(cls)}
        unknown = set(values) - names
        if unknown:
            raise PlanError(f'unknown planner parameters: {sorted(unknown)}')
        p = cls(**values)
        p.validate()
        return p

    def timing(self) -> TimingSettings:
        return TimingSettings(self.weld_speed, self.return_speed, self.transit_speed,
                              self.contour_speed, self.lead_in, self.dwell, 0.005, self.delta,
                              self.max_step)


@dataclass
class PlanResult:
    plan: np.ndarray                  # PLAN_DTYPE, execution order, layer 0 first
    eroded: BezierNetwork
    reference: BezierNetwork
    z: np.ndarray                     # the measurement frame's z (mean normal, outward)
    boundary: Intersection            # layer 1's boundary: the erosion boundary
    layers: list[Layer]
    paths: list[np.ndarray]
    figures: dict[str, float]
    layer_figures: list[dict[str, float]]
    warnings: list[str] = field(default_factory=list)
    grid: Optional[np.ndarray] = None


def plan_weld(grid: np.ndarray, params: Optional[WeldParameters] = None) -> PlanResult:
    """Plan the weld of the erosion in a measured grid (rows, cols, 3) m. Raises PlanError."""
    p = params or WeldParameters()
    p.validate()
    t0 = time.perf_counter()
    P, warnings = check_and_fill(grid, p.max_hole_fraction, p.max_hole_points)
    S_e = BezierNetwork.from_grid(P)
    S_r = reference_surface(P)
    outward = np.asarray(p.outward, dtype=float) / np.linalg.norm(p.outward)
    m, n = P.shape[:2]
    uu, vv = np.meshgrid(np.linspace(0, n - 1, 2 * n), np.linspace(0, m - 1, 2 * m))
    d = S_e.evaluate(uu.ravel(), vv.ravel())
    z = oriented_normals(d, outward).mean(axis=0)
    z /= np.linalg.norm(z)
    figures: dict[str, float] = {'grid_rows': m, 'grid_cols': n}
    figures['fit_rms_m'] = float(np.sqrt(np.mean(np.sum(
        (S_e.points(*np.meshgrid(np.arange(n), np.arange(m)))
         - P.reshape(-1, 3)) ** 2, axis=1))))
    t1 = time.perf_counter()
    boundary = layer_boundary(S_e, S_r, z, p.erosion_threshold, p.eps)
    figures['boundary_s'] = time.perf_counter() - t1
    direction = p.path_direction
    if direction == 'auto':
        direction = _long_direction(S_e, boundary)
    # reference path at the edge of the surface, paths across the whole surface at dc/2
    umax, vmax = S_e.domain()
    ref = iso_path(S_e, direction, 0.0, p.dense_step)
    side = _side_into_domain(S_e, ref, direction, outward, p)
    settings = PathSettings(dc_path=p.dc / 2, w=p.w, dense_step=p.dense_step)
    paths, loops_cut = parallel_paths(S_e, ref, settings, outward, side)
    figures['paths'] = len(paths)
    figures['path_loops_cut'] = loops_cut
    step_uv = p.dense_step / _mean_spacing(P)
    layers = []
    if boundary.loops:
        layers = plan_layers(S_e, S_r, z, paths, p.cd, p.erosion_threshold, p.eps,
                             int(p.max_layers), min_length_uv=p.dc / _mean_spacing(P),
                             first_boundary=boundary)
    else:
        warnings.append('no erosion found (the surfaces do not intersect): zero layers')
    timing = p.timing()
    parts = []
    if boundary.loops:
        lp = boundary.loops[0].uv
        dd = S_e.evaluate(lp[:, 0], lp[:, 1])
        t_ref = (dd.Su if direction == 'u' else dd.Sv).mean(axis=0)
        parts.append(contour_samples(S_e, boundary.loops, outward, timing,
                                     t_ref / np.linalg.norm(t_ref)))
    for layer in layers:
        if layer.beads:
            parts.append(layer_samples(S_e, layer, z, outward, timing))
    plan = np.concatenate(parts) if parts else np.zeros(0, dtype=PLAN_DTYPE)
    figures['plan_s'] = time.perf_counter() - t0
    result = PlanResult(plan, S_e, S_r, z, boundary, layers, paths, figures, [], warnings, P)
    _quality(result, p, step_uv)
    figures['total_s'] = time.perf_counter() - t0
    return result


def _mean_spacing(P: np.ndarray) -> float:
    du = np.linalg.norm(np.diff(P, axis=1), axis=2).mean()
    dv = np.linalg.norm(np.diff(P, axis=0), axis=2).mean()
    return float(0.5 * (du + dv))


def _long_direction(S: BezierNetwork, boundary: Intersection) -> str:
    """'u' or 'v': the parameter direction whose tangent best follows the region's long axis."""
    if boundary.loops:
        pts = np.vstack([lp.xyz for lp in boundary.loops])
        uv = np.vstack([lp.uv for lp in boundary.loops])
    else:
        umax, vmax = S.domain()
        g = np.array(np.meshgrid(np.linspace(0, umax, 9), np.linspace(0, vmax, 9))).reshape(2, -1)
        uv = g.T
        pts = S.points(uv[:, 0], uv[:, 1])
    c = pts - pts.mean(axis=0)
    axis = np.linalg.svd(c, full_matrices=False)[2][0]
    d = S.evaluate(uv[:, 0], uv[:, 1])
    su = np.abs(np.sum(d.Su / np.linalg.norm(d.Su, axis=1)[:, None] * axis, axis=1)).mean()
    sv = np.abs(np.sum(d.Sv / np.linalg.norm(d.Sv, axis=1)[:, None] * axis, axis=1)).mean()
    return 'u' if su >= sv else 'v'


def _side_into_domain(S, ref, direction, outward, p) -> float:
    from .paths import offset_path
    s = PathSettings(dc_path=p.dc / 2, w=p.w)
    nxt, _ = offset_path(S, ref, s, outward, 1.0)
    k = 1 if direction == 'u' else 0
    return 1.0 if np.median(nxt[:, k] - ref[:, k]) > 0 else -1.0


def _quality(r: PlanResult, p: WeldParameters, step_uv: float) -> None:
    """Quality figures (issue: fit RMS, boundary closure and deviation, per layer beads, length,
    coverage, gaps, cavity and deposited volumes)."""
    f = r.figures
    b = r.boundary
    f['boundary_loops'] = len(b.loops)
    if b.loops:
        f['boundary_points'] = int(sum(len(lp.xyz) for lp in b.loops))
        f['boundary_length_m'] = float(sum(lp.length for lp in b.loops))
        f['boundary_closure_gap_m'] = float(max(lp.closed_gap for lp in b.loops))
        f['boundary_max_step_m'] = float(max(lp.max_gap for lp in b.loops))
        offset = p.erosion_threshold * r.z
        dev_e = max(float(np.linalg.norm(r.eroded.points(lp.uv[:, 0], lp.uv[:, 1]) + offset
                                         - lp.xyz, axis=1).max()) for lp in b.loops)
        dev_r = max(float(np.linalg.norm(r.reference.points(lp.uv_b[:, 0], lp.uv_b[:, 1])
                                         - lp.xyz, axis=1).max()) for lp in b.loops)
        f['boundary_dev_eroded_m'] = dev_e
        f['boundary_dev_reference_m'] = dev_r
    # cavity volume: depth between the surfaces over the eroded region
    umax, vmax = r.eroded.domain()
    h = 0.4
    uu, vv = np.meshgrid(np.arange(0, umax + 1e-9, h), np.arange(0, vmax + 1e-9, h))
    uv = np.column_stack([uu.ravel(), vv.ravel()])
    de = r.eroded.evaluate(uv[:, 0], uv[:, 1])
    sr = r.reference.points(uv[:, 0], uv[:, 1])
    depth = (sr - de.S) @ r.z
    dA = np.linalg.norm(np.cross(de.Su, de.Sv), axis=1) * h * h
    region = inside(b.loops, uv) if b.loops else np.zeros(len(uv), bool)
    f['cavity_volume_m3'] = float(np.sum(np.clip(depth, 0, None)[region] * dA[region]))
    f['region_area_m2'] = float(dA[region].sum())
    f['max_depth_m'] = float(depth.max())
    f['layers'] = len(r.layers)
    deposited = 0.0
    r.layer_figures = []
    for layer in r.layers:
        lf = _layer_quality(r, layer, p, uv, region if layer.k == 1 else None, de.S)
        deposited += lf['deposited_volume_m3']
        r.layer_figures.append(lf)
    f['deposited_volume_m3'] = deposited
    f['plan_points'] = int(len(r.plan))


def _layer_quality(r: PlanResult, layer: Layer, p: WeldParameters, uv_grid, region, pts_grid
                   ) -> dict[str, float]:
    S = r.eroded
    beads = [S.points(bd.uv[:, 0], bd.uv[:, 1]) for bd in layer.beads]
    length = float(sum(np.linalg.norm(np.diff(b, axis=0), axis=1).sum() for b in beads))
    lf = {'layer': layer.k, 'beads': len(beads), 'weld_length_m': length,
          'deposited_volume_m3': p.dc * p.cd * length}
    in_layer = inside(layer.loops, uv_grid)
    if beads and in_layer.any():
        dense = np.vstack([_densify(b, 0.0005) for b in beads])
        dist, _ = cKDTree(dense).query(pts_grid[in_layer])
        lf['coverage_pct'] = float(100.0 * np.mean(dist <= p.dc / 2 + 1e-9))
    else:
        lf['coverage_pct'] = 0.0
    # gaps between beads of neighbouring paths, measured on the surface
    by_path: dict[int, list[np.ndarray]] = {}
    for bd, pts in zip(layer.beads, beads):
        by_path.setdefault(bd.path, []).append(_densify(pts, 0.0005))
    keys = sorted(by_path)
    gaps = []
    for a, c in zip(keys[:-1], keys[1:]):
        if c - a != 2:
            continue
        A, C = np.vstack(by_path[a]), np.vstack(by_path[c])
        dist, _ = cKDTree(C).query(A)
        gaps.append(dist[dist < 2 * p.dc])
    gaps = np.concatenate(gaps) if gaps else np.zeros(0)
    lf['min_gap_m'] = float(gaps.min()) if gaps.size else float('nan')
    lf['max_gap_m'] = float(gaps.max()) if gaps.size else float('nan')
    rows = r.plan[(r.plan['layer'] == layer.k) & (r.plan['kind'] == KIND_WELD)]
    lf['weld_points'] = int(len(rows))
    lf['points'] = int(np.sum(r.plan['layer'] == layer.k))
    return lf


def _densify(P: np.ndarray, step: float) -> np.ndarray:
    if len(P) < 2:
        return P
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)])
    t = np.linspace(0, s[-1], max(2, int(s[-1] / step) + 1))
    return np.column_stack([np.interp(t, s, P[:, k]) for k in range(3)])


def write_plan_csv(path: Path, plan: np.ndarray) -> None:
    """The plan as CSV (header: the /roboturb/plan field names), written atomically."""
    import io
    import os
    import tempfile
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    buf.write(','.join(PLAN_DTYPE.names) + '\n')
    fmt = ['%.9g'] * 9 + ['%d', '%d', '%d', '%.6f']
    np.savetxt(buf, np.column_stack([plan[n].astype(float) for n in PLAN_DTYPE.names]),
               delimiter=',', fmt=fmt)
    fd, tmp = tempfile.mkstemp(prefix=f'.{path.name}.', dir=path.parent)
    with os.fdopen(fd, 'w') as fh:
        fh.write(buf.getvalue())
    os.replace(tmp, path)
