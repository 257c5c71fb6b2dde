"""The weld planner: measured grid -> surfaces -> erosion boundary -> paths -> layers -> plan
(seed 001, chapter 2, Algorithm 1, §7.2), with quality figures. No ROS imports.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np
from scipy.spatial import cKDTree

from roboturb_msgs_py.budget import UNLIMITED, Budget
from roboturb_msgs_py.cell_scale import scale_refusal
from roboturb_msgs_py.files import write_text_atomic
from roboturb_msgs_py.layout import KIND_WELD, PLAN_DTYPE
from roboturb_msgs_py.params import param, specs_of, validate_values

from .bezier import BezierNetwork
from .coons import reference_surface
from .grid_check import PlanError, border_erosion, check_and_fill
from .intersection import Intersection
from .layers import Layer, LayerSettings, inside, layer_boundary, plan_layers
from .paths import PathSettings, iso_path, oriented_normals, parallel_paths
from .weld_plan import TimingSettings, contour_samples, layer_samples


def _check_direction(v: Any) -> Optional[str]:
    return None if v in ('auto', 'u', 'v') else f"must be 'auto', 'u' or 'v', got {v!r}"


def _check_outward(v: Any) -> Optional[str]:
    return None if np.linalg.norm(np.asarray(v, float)) > 1e-9 else 'must be a non-zero vector'


@dataclass
class WeldParameters:
    """Every parameter of the planner, with defaults (seed 001, §2.4.2 and §7.2)."""

    dc: float = param(0.006, 'distance between beads of a layer, m', 1e-4, 0.1)
    cd: float = param(0.003, 'layer height (bead height), m', 1e-4, 0.05)
    w: float = param(0.003, 'electrode tip to surface distance of eq. 2.5, m', 1e-5, 0.1)
    delta: float = param(1e-4, 'chord tolerance of eq. 2.1, m', 1e-7, 0.01)
    eps: float = param(1e-4, 'intersection tolerance: largest final box diagonal, m', 1e-7, 0.01)
    seed_eps: float = param(1e-4, 'a finer eps subdivides to this box only and follows the '
                            'loops found there to eps (loops under ~8 seed_eps are not '
                            'found), m', 1e-7, 0.01)
    weld_speed: float = param(0.025, 'weld speed, m/s', 1e-4, 1.0)
    return_speed: float = param(0.05, 'return speed (pilot arc only), m/s', 1e-4, 1.0)
    transit_speed: float = param(0.05, 'transit speed between beads, m/s', 1e-4, 1.0)
    contour_speed: float = param(0.02, 'speed along the contour (layer 0), m/s', 1e-4, 1.0)
    max_layers: int = param(20, 'largest number of layers', 1, 1000)
    # a loop this short encloses a pit about 3 mm across, a third of the bead spacing: the
    # contour's bead would weld it as one spot (on a fine scan most such loops are the laser's
    # noise around the threshold: 61 of 62 loops at 1 mm spacing are under 8 mm)
    min_contour_loop: float = param(0.01, 'erosion loops shorter than this are left out of the '
                                    'contour pass, each named in the plan\'s warnings, m',
                                    0.0, 1.0)
    path_direction: str = param('auto', "'auto' (the region's long direction), 'u' or 'v'",
                                check=_check_direction)
    erosion_threshold: float = param(5e-4, 'depth below the reference that counts as erosion, m',
                                     0.0, 0.05)
    lead_in: float = param(2.0, 'time before the first sample of each layer, s', 0.0, 60.0)
    dwell: float = param(0.5, 'time at each change of segment, s', 0.0, 60.0)
    max_step: float = param(0.004, 'longest step along a path (IK and driver sampling), m',
                            1e-4, 0.1)
    dense_step: float = param(0.001, 'spacing of the dense path polylines, m', 1e-5, 0.01)
    curvature_window: float = param(PathSettings.curvature_window, 'R* of eq. 2.5 from the '
                                    'normal curvature averaged over this arc length (0: each '
                                    "point's own, as the thesis), m", 0.0, 0.1)
    smooth_window: float = param(PathSettings.smooth_window, 'each new path smoothed over this '
                                 'arc length before the next offset (0: not at all, as the '
                                 'thesis: its loops are then cut by §2.5 alone), m', 0.0, 0.1)
    outward: tuple = param((0.0, 0.0, 1.0), 'the side of the surface the torch and scanner are '
                           'on (3-vector)', -1.0, 1.0, 3, _check_outward)
    max_hole_fraction: float = param(0.05, 'largest fraction of missing points that is filled',
                                     0.0, 0.5)
    max_hole_points: int = param(9, 'largest hole (points) that is filled', 0, 10000)

    def validate(self) -> None:
        """Raise PlanError naming the first bad parameter (ranges, then combinations)."""
        reason = validate_values(specs_of(WeldParameters),
                                 {f.name: getattr(self, f.name) for f in fields(self)})
        if reason:
            raise PlanError(f'parameter {reason}')
        if self.delta >= self.dc:
            raise PlanError(f'parameter delta ({self.delta}) must be smaller than dc ({self.dc})')
        if self.delta >= self.max_step:
            raise PlanError(f'parameter delta ({self.delta}) must be smaller than max_step '
                            f'({self.max_step})')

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


@dataclass(frozen=True)
class PlanBudget:
    """Time and memory a plan may take, derived from its grid's size: the default 31 x 61 grid
    plans in 2-3 s and 151 x 301 in 8 s here, with the resident memory growing by a few
    hundred MiB; a plan past its budget is stopped with the reason.
    """

    seconds: float = 120.0               # for any grid,
    seconds_per_point: float = 5e-4      # and per grid point (1 000 000 points: 620 s)
    memory_bytes: float = 768 * 2 ** 20
    memory_per_point: float = 1024.0

    def for_grid(self, rows: int, cols: int, cancelled=None) -> Budget:
        points = rows * cols
        return Budget(f'plan of a {rows} x {cols} grid', self.seconds
                      + self.seconds_per_point * points,
                      self.memory_bytes + self.memory_per_point * points, cancelled)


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
    loops_cut_xyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))   # §2.5, m


def plan_weld(grid: np.ndarray, params: Optional[WeldParameters] = None,
              progress: Optional[Callable[[float], None]] = None,
              budget: Budget = UNLIMITED) -> PlanResult:
    """Plan the weld of the erosion in a measured grid (rows, cols, 3) m. Raises PlanError, or
    budget.Stopped when the ``budget`` (e.g. :meth:`PlanBudget.for_grid`) runs out or cancels.

    ``progress(percent)`` is called as the stages complete (surfaces, boundary, paths, layers,
    samples).
    """
    report = progress or (lambda percent: None)
    p = params or WeldParameters()
    p.validate()
    t0 = time.perf_counter()
    refusal = scale_refusal(grid, 'grid')
    if refusal:
        raise PlanError(refusal)
    P, warnings = check_and_fill(grid, p.max_hole_fraction, p.max_hole_points)
    budget.check('the surfaces')
    edge = border_erosion(P, p.erosion_threshold)
    if edge:
        warnings.append(edge)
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
    report(10.0)
    t1 = time.perf_counter()
    boundary = layer_boundary(S_e, S_r, z, p.erosion_threshold, p.eps, p.seed_eps, budget)
    figures['boundary_s'] = time.perf_counter() - t1
    report(30.0)
    budget.check('the paths')
    direction = p.path_direction
    if direction == 'auto':
        direction = _long_direction(S_e, boundary)
    # reference path at the edge of the surface, paths across the whole surface at dc/2
    ref = iso_path(S_e, direction, 0.0, p.dense_step)
    side = _side_into_domain(S_e, ref, direction, outward, p)
    removed: list = []
    paths, loops_cut = parallel_paths(S_e, ref, _path_settings(p), outward, side, removed,
                                      budget=budget)
    figures['paths'] = len(paths)
    figures['path_loops_cut'] = loops_cut
    report(45.0)
    step_uv = p.dense_step / _mean_spacing(P)
    layers = []
    if boundary.loops:
        stacking = LayerSettings(p.cd, p.erosion_threshold, p.eps, int(p.max_layers),
                                 p.dc / _mean_spacing(P), p.seed_eps)
        layers = plan_layers(S_e, S_r, z, paths, stacking, first_boundary=boundary,
                             budget=budget)
    else:
        warnings.append('no erosion found (the surfaces do not intersect): zero layers')
    warnings += _unclosed_warnings(boundary, layers)
    warnings += _short_loop_warnings(boundary, p.min_contour_loop)
    report(75.0)
    budget.check('the samples')
    plan = _samples(S_e, boundary, layers, z, outward, direction, p)
    figures['plan_s'] = time.perf_counter() - t0
    report(90.0)
    result = PlanResult(plan, S_e, S_r, z, boundary, layers, paths, figures, [], warnings, P,
                        _points_of(S_e, removed))
    _quality(result, p, step_uv)
    figures['total_s'] = time.perf_counter() - t0
    return result


def _unclosed_warnings(boundary: Intersection, layers: list[Layer]) -> list[str]:
    """A warning per boundary (the erosion's, then each layer's) with curves of intersection
    points that could not be ordered into closed loops and are not in the plan.
    """
    out = []
    named = [('the erosion boundary', boundary)] + [
        (f"layer {lay.k}'s boundary", lay.boundary) for lay in layers
        if lay.boundary is not boundary]
    for name, b in named:
        if b.unclosed:
            points, centre = b.unclosed[0]
            out.append(f'{name}: {len(b.unclosed)} curve(s) of intersection points do not '
                       f'close and are left out of the plan, the largest {points} points '
                       f'around {np.round(centre, 4).tolist()} m')
    return out


def _short_loop_warnings(boundary: Intersection, shortest: float) -> list[str]:
    """One warning for the erosion loops shorter than ``shortest`` (m), left out of the
    contour: how many, the longest of them and where.
    """
    short = [lp for lp in boundary.loops if lp.length < shortest]
    if not short:
        return []
    longest = max(short, key=lambda lp: lp.length)
    where = np.round(longest.xyz.mean(axis=0), 4).tolist()
    return [f'the contour leaves out {len(short)} of the {len(boundary.loops)} erosion loops, '
            f'shorter than min_contour_loop ({shortest * 1e3:g} mm): the longest '
            f'{longest.length * 1e3:.1f} mm around {where} m']


def _samples(S_e: BezierNetwork, boundary: Intersection, layers: list[Layer], z: np.ndarray,
             outward: np.ndarray, direction: str, p: WeldParameters) -> np.ndarray:
    """The plan (PLAN_DTYPE): the contour (the boundary's loops of at least
    ``min_contour_loop``, welded along the mean ``direction`` tangent of the longest), then
    every layer's beads, timed by the weld parameters.
    """
    timing = p.timing()
    parts = []
    welded = [lp for lp in boundary.loops if lp.length >= p.min_contour_loop]
    if welded:
        lp = welded[0].uv
        dd = S_e.evaluate(lp[:, 0], lp[:, 1])
        t_ref = (dd.Su if direction == 'u' else dd.Sv).mean(axis=0)
        parts.append(contour_samples(S_e, welded, outward, timing,
                                     t_ref / np.linalg.norm(t_ref)))
    for layer in layers:
        if layer.beads:
            parts.append(layer_samples(S_e, layer, z, outward, timing))
    return np.concatenate(parts) if parts else np.zeros(0, dtype=PLAN_DTYPE)


def _points_of(S: BezierNetwork, uv_pieces: list[np.ndarray]) -> np.ndarray:
    """The surface's points (M, 3) at the (u, v) of the pieces (each (k, 2))."""
    if not uv_pieces:
        return np.zeros((0, 3))
    uv = np.vstack(uv_pieces)
    return S.points(uv[:, 0], uv[:, 1]).reshape(-1, 3)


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


def _path_settings(p: WeldParameters) -> PathSettings:
    """The parallel paths' settings (dc/2 between paths: interleaved layers, §2.4.2)."""
    return PathSettings(dc_path=p.dc / 2, w=p.w, dense_step=p.dense_step,
                        curvature_window=p.curvature_window, smooth_window=p.smooth_window)


def _side_into_domain(S, ref, direction, outward, p) -> float:
    from .paths import offset_path
    s = _path_settings(p)
    nxt, _ = offset_path(S, ref, s, outward, 1.0)
    k = 1 if direction == 'u' else 0
    return 1.0 if np.median(nxt[:, k] - ref[:, k]) > 0 else -1.0


def _quality(r: PlanResult, p: WeldParameters, step_uv: float) -> None:
    """Quality figures (issue: fit RMS, boundary closure and deviation, per layer beads, length,
    coverage, gaps, cavity and deposited volumes).
    """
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
    buf = io.StringIO()
    buf.write(','.join(PLAN_DTYPE.names) + '\n')
    fmt = ['%.9g'] * 9 + ['%d', '%d', '%d', '%.6f']
    np.savetxt(buf, np.column_stack([plan[n].astype(float) for n in PLAN_DTYPE.names]),
               delimiter=',', fmt=fmt)
    write_text_atomic(path, buf.getvalue())


def load_compiled() -> None:
    """Load the planner's compiled kernels (numba's cache; compiled where it has none) with a
    plan of a small synthetic crater (~0.1 s from the cache): a node calls this before it
    spins, so that its first plan does not hold the interpreter lock loading them (parameter
    answers waited up to 0.3 s on a loaded machine).
    """
    x = (np.arange(25) - 12) * 0.005
    X, Y = np.meshgrid(x, x)
    Z = -0.004 * np.exp(-0.5 * (X ** 2 + Y ** 2) / 0.015 ** 2)
    plan_weld(np.stack([X, Y, Z], -1), WeldParameters(erosion_threshold=2e-4))
