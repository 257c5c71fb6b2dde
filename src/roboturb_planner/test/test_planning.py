"""Parallel paths, intersection, loops, layers and bad input (seed 001, §2.2-2.5, Algorithm 1)."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from roboturb_msgs_py.budget import UNLIMITED
from roboturb_planner.bezier import BezierNetwork
from roboturb_planner.geometry import lateral_step
from roboturb_planner.grid_check import PlanError
from roboturb_planner.intersection import intersect
from roboturb_planner.layers import inside
from roboturb_planner.paths import (
    PathSettings,
    find_self_crossing,
    iso_path,
    parallel_paths,
    resample,
)
from roboturb_planner.planner import WeldParameters, plan_weld

UP = np.array([0.0, 0.0, 1.0])


def _plane(n=31, m=31, h=0.005):
    x, y = np.arange(n) * h, np.arange(m) * h
    X, Y = np.meshgrid(x, y)
    return np.stack([X, Y, 0 * X], axis=-1)


def _spacings(S, paths):
    out = []
    for a, b in zip(paths[:-1], paths[1:]):
        A, B = S.points(*a.T), S.points(*resample(S, b, 0.0002).T)
        d, _ = cKDTree(B).query(A[10:-10])
        out.append(d)
    return np.concatenate(out)


def test_parallel_paths_on_a_plane_are_dc_over_2_apart():
    # the reference across the middle of a 150 x 150 mm plane: 75 mm of room on each side
    S = BezierNetwork.from_grid(_plane())
    ref = iso_path(S, 'u', 15.0, 0.001)
    for side in (1.0, -1.0):
        paths, _ = parallel_paths(S, ref, PathSettings(0.003, 0.012), UP, side)
        assert len(paths) >= 20           # 75 mm / 3 mm = 25 steps before the edge
        np.testing.assert_allclose(_spacings(S, paths[:20]), 0.003, rtol=0.01)


@pytest.mark.parametrize('outward,case', [((0, 0, 1.0), 'away'), ((0, 0, -1.0), 'towards')])
def test_spacing_on_cylinders_follows_eq_2_5(outward, case):
    R, w, dc2 = 0.5, 0.012, 0.003
    n = 41
    x = np.linspace(-0.1, 0.1, n)
    th = np.linspace(-0.2, 0.2, n) / R
    X, T = np.meshgrid(x, th)
    S = BezierNetwork.from_grid(np.stack([X, R * np.sin(T), R * np.cos(T)], axis=-1))
    ref = iso_path(S, 'u', (n - 1) / 2, 0.001)      # across the middle: room on both sides
    o = np.array(outward)
    paths, _ = parallel_paths(S, ref, PathSettings(dc2, w), o, 1.0)
    assert len(paths) >= 20
    # R* = 1/k with k = II/I for the normal towards the torch: the outside of the cylinder
    # bends away (R* = -R), the inside towards it (R* = +R).
    Rstar = -R if case == 'away' else R
    expected = float(lateral_step(dc2, w, np.array([Rstar]))[0])
    assert abs(expected - dc2) > 0.02 * dc2           # the curvature effect is measurable
    np.testing.assert_allclose(_spacings(S, paths[:20]), expected, rtol=0.01)


def test_plane_paraboloid_intersection_is_the_circle():
    x = np.linspace(-0.1, 0.1, 41)
    X, Y = np.meshgrid(x, x)
    plane = BezierNetwork.from_grid(np.stack([X, Y, 0 * X], -1))
    par = BezierNetwork.from_grid(np.stack([X, Y, (X ** 2 + Y ** 2) / 0.4 - 0.01], -1))
    eps = 1e-4
    I = intersect(par, plane, eps)
    r0 = math.sqrt(0.01 * 0.4)
    assert len(I.loops) == 1
    lp = I.loops[0]
    dist = np.hypot(np.hypot(lp.xyz[:, 0], lp.xyz[:, 1]) - r0, lp.xyz[:, 2])
    assert dist.max() <= eps
    raw = np.hypot(np.hypot(I.xyz[:, 0], I.xyz[:, 1]) - r0, I.xyz[:, 2])   # box centres
    assert raw.max() <= eps
    assert lp.max_gap <= 3 * eps and lp.closed_gap <= 3 * eps
    assert abs(lp.length - 2 * math.pi * r0) < 0.01 * r0


def _v_reference(S):
    u = np.linspace(0, 30, 400)
    v = 0.4 * np.abs(u - 15) + 2.0           # a sharp V opening towards +v
    return resample(S, np.column_stack([u, v]), 0.001)


def test_loops_are_removed_and_would_otherwise_cross():
    S = BezierNetwork.from_grid(_plane())
    ref = _v_reference(S)
    kw = dict(dc_path=0.003, w=0.0, max_paths=8, smooth_window=0.0)
    without, _ = parallel_paths(S, ref, PathSettings(remove_loops=False, **kw), UP, 1.0)
    if np.median(without[1][:, 1] - 2.0) < np.median(ref[:, 1] - 2.0):
        side = -1.0
    else:
        side = 1.0
    without, _ = parallel_paths(S, ref, PathSettings(remove_loops=False, **kw), UP, side)
    assert any(find_self_crossing(p) is not None for p in without[1:])
    with_h, cut = parallel_paths(S, ref, PathSettings(remove_loops=True, **kw), UP, side)
    assert cut > 0
    assert all(find_self_crossing(p) is None for p in with_h)


def _crater_grid(D, sigma=0.02, n=41, h=0.005):
    x = (np.arange(n) - n // 2) * h
    X, Y = np.meshgrid(x, x)
    Z = -D * np.exp(-0.5 * (X ** 2 + Y ** 2) / sigma ** 2)
    return np.stack([X, Y, Z], -1)


def test_layers_fill_a_crater_of_known_depth():
    D, cd, dc = 0.010, 0.003, 0.006
    r = plan_weld(_crater_grid(D), WeldParameters(cd=cd, dc=dc, erosion_threshold=2e-4))
    assert len(r.layers) == math.ceil(D / cd) == 4      # layer k exists while (k-1) cd < D
    for outer, inner in zip(r.layers[:-1], r.layers[1:]):   # nested boundaries
        pts = np.vstack([lp.uv for lp in inner.loops])
        assert inside(outer.loops, pts).all()
    S = r.eroded
    l1 = np.vstack([S.points(*b.uv.T) for b in r.layers[0].beads])
    l2 = [S.points(*b.uv.T) for b in r.layers[1].beads]
    tree = cKDTree(l1)
    d = np.concatenate([tree.query(b[5:-5])[0] for b in l2])   # away from the bead ends
    assert np.all(np.abs(d - dc / 2) <= 0.1 * dc)


def test_flat_surface_gives_zero_layers_and_a_warning():
    r = plan_weld(_plane())
    assert len(r.layers) == 0 and len(r.plan) == 0
    assert any('no erosion' in w for w in r.warnings)


def test_isolated_holes_are_filled_with_a_warning():
    G = _crater_grid(0.008)
    G[10, 12] = np.nan
    G[20, 21:23] = np.nan
    r = plan_weld(G)
    assert any('filled 3 missing points' in w for w in r.warnings)
    assert np.isfinite(r.grid).all() and len(r.layers) >= 1


@pytest.mark.parametrize('mutate,match', [
    (lambda G: G.__setitem__((0, 5), np.nan), 'NaN on the grid border at rows 0, columns 5'),
    (lambda G: G.__setitem__((slice(10, 14), slice(10, 14)), np.nan),
     'hole of 16 missing points .* at rows 10-13, columns 10-13'),
    (lambda G: G.__setitem__((slice(1, 40), slice(1, 40, 3)), np.nan), r'missing points \('),
])
def test_bad_holes_are_rejected_naming_rows_and_columns(mutate, match):
    G = _crater_grid(0.008)
    mutate(G)
    with pytest.raises(PlanError, match=match):
        plan_weld(G)


def test_small_folded_and_bad_parameters_are_rejected():
    with pytest.raises(PlanError, match='3 x 5 points; at least 4 x 4'):
        plan_weld(_plane(5, 3))
    G = _plane()
    G[12, :, 1], G[13, :, 1] = G[13, :, 1].copy(), G[12, :, 1].copy()   # rows 12, 13 cross
    with pytest.raises(PlanError, match='folded grid: 30 cells between rows 12-13'):
        plan_weld(G)
    with pytest.raises(PlanError, match='dc = -0.006 is below its minimum'):
        plan_weld(_plane(), WeldParameters(dc=-0.006))
    with pytest.raises(PlanError, match='eps must be finite, got nan'):
        plan_weld(_plane(), WeldParameters(eps=float('nan')))


def test_crossing_number_matches_analytic_regions():
    """The compiled even-odd test against shapes whose inside is known in closed form: a
    disc (polygon of 720 vertices, points kept 1e-4 away from the circle, where the chords
    deviate by at most R (1 - cos(pi/720)) = 9.5e-7), an L-shaped non-convex polygon, and a
    ring of two loops (even-odd: the hole is outside)."""
    from roboturb_planner.intersection import Loop
    rng = np.random.default_rng(7)
    pts = rng.uniform(-1.2, 1.2, (20000, 2))
    a = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    disc = np.column_stack([np.cos(a), np.sin(a)])
    r = np.hypot(pts[:, 0], pts[:, 1])
    keep = np.abs(r - 1) > 1e-4
    got = inside([Loop(None, disc, None)], pts)
    assert np.array_equal(got[keep], (r < 1)[keep])
    ell = np.array([[0, 0], [1, 0], [1, 0.4], [0.4, 0.4], [0.4, 1], [0, 1], [0, 0]], float)
    expect = ((pts >= 0) & (pts <= 1)).all(1) & ~((pts[:, 0] > 0.4) & (pts[:, 1] > 0.4))
    assert np.array_equal(inside([Loop(None, ell, None)], pts), expect)
    ring = inside([Loop(None, disc, None), Loop(None, 0.5 * disc, None)], pts)
    keep &= np.abs(r - 0.5) > 1e-4
    assert np.array_equal(ring[keep], ((r < 1) & (r > 0.5))[keep])


@pytest.mark.parametrize('room', [100_000, 50])
def test_chunked_subdivision_is_the_serial_one(monkeypatch, room):
    """The subdivision run in chunks on every core gives the serial kernel's points in the
    same order, also where chunks overflow their buffers and are done again (room 50), and
    reports more than max_points as the serial kernel does (n = -1)."""
    import roboturb_planner.intersection as inter
    monkeypatch.setattr(inter, '_WORKERS', 2)
    monkeypatch.setattr(inter, '_CHUNK_ROOM', room)
    monkeypatch.setattr(inter, '_ROOM_PER_PAIR', 1024 if room > 1000 else 1)
    A = BezierNetwork.from_grid(_plane(41, 41))
    g = _plane(41, 41)
    g[..., 2] = 0.02 * np.exp(-((g[..., 0] - 0.1) ** 2 + (g[..., 1] - 0.1) ** 2) / 0.004) - 0.01
    B = BezierNetwork.from_grid(g)
    ia, ib = inter._initial_pairs(A, B)
    assert len(ia) >= 64
    n_a = A.cols - 1
    idx = np.arange((A.rows - 1) * n_a)
    uv = np.column_stack([idx % n_a, idx // n_a]).astype(float)
    args = (np.ascontiguousarray(A.nets.reshape(-1, 4, 4, 3)), uv,
            np.ascontiguousarray(B.nets.reshape(-1, 4, 4, 3)), uv, ia.astype(np.int64),
            ib.astype(np.int64), 1e-4)
    serial = inter.subdivide_pairs(*args, 4_000_000, 24)
    chunked = inter._subdivide(*args, (4_000_000, 24), UNLIMITED)
    n = serial[3]
    assert n > 1000 and chunked[3] == n and chunked[4] == serial[4]
    for k in range(3):
        np.testing.assert_array_equal(chunked[k][:n], serial[k][:n])
    assert inter._subdivide(*args, (n - 1, 24), UNLIMITED)[3] == -1


def _gauss_newton_numpy(A, B, ua, ub, steps):
    """The refinement in numpy (the formulation before the compiled kernel): minimum-norm steps
    J^T (J J^T)^-1 (B - A), J = [A_u A_v -B_u -B_v], by BezierNetwork.evaluate and LAPACK."""
    for _ in range(steps):
        da, db = A.evaluate(ua[:, 0], ua[:, 1]), B.evaluate(ub[:, 0], ub[:, 1])
        J = np.stack([da.Su, da.Sv, -db.Su, -db.Sv], axis=2)
        JJt = J @ J.transpose(0, 2, 1) + 1e-18 * np.eye(3)
        step = (J.transpose(0, 2, 1) @ np.linalg.solve(JJt, (db.S - da.S)[:, :, None]))[..., 0]
        ua, ub = ua + step[:, :2], ub + step[:, 2:]
    return ua, ub


@pytest.mark.parametrize('workers', [1, 2])
def test_compiled_refinement_is_the_numpy_gauss_newton(monkeypatch, workers):
    """The compiled Gauss-Newton (one core or split over two) against numpy's on the
    paraboloid-plane pair: the same parameters to round-off after each number of steps, and
    the refined points on the analytic circle to 1e-12 m."""
    import roboturb_planner.intersection as inter
    from roboturb_planner.refine_kernel import gauss_newton
    monkeypatch.setattr(inter, '_WORKERS', workers)
    x = np.linspace(-0.1, 0.1, 41)
    X, Y = np.meshgrid(x, x)
    plane = BezierNetwork.from_grid(np.stack([X, Y, 0 * X], -1))
    par = BezierNetwork.from_grid(np.stack([X, Y, (X ** 2 + Y ** 2) / 0.4 - 0.01], -1))
    rng = np.random.default_rng(4)
    phi = rng.uniform(0, 2 * np.pi, 6000)
    r0 = math.sqrt(0.01 * 0.4)
    # start 0.3 mm off the circle, in the parameters of both surfaces (u = 200 x + 20)
    start = np.column_stack([np.cos(phi), np.sin(phi)]) * (r0 + 3e-4) * 200 + 20
    for steps in (1, 2, 3):
        ua, ub = start.copy(), start + rng.normal(scale=0.02, size=start.shape)
        ref_a, ref_b = _gauss_newton_numpy(par, plane, ua, ub, steps)
        pa, pb = np.empty((len(ua), 3)), np.empty((len(ua), 3))
        gauss_newton(par.nets, plane.nets, ua, ub, steps, pa, pb)
        np.testing.assert_allclose(ua, ref_a, atol=1e-11)
        np.testing.assert_allclose(ub, ref_b, atol=1e-11)
        np.testing.assert_allclose(pa, par.points(*ua.T), atol=1e-15)
    xyz, uva, _ = inter.refine_points(par, plane, start, start.copy(), None, 1e-4)
    assert len(xyz) == len(start)
    assert np.abs(np.hypot(xyz[:, 0], xyz[:, 1]) - r0).max() < 1e-12
    assert np.abs(xyz[:, 2]).max() < 1e-12


def test_seeded_boundary_follows_the_circle_to_eps():
    """Subdivided to 0.1 mm only, the loop followed to eps = 0.01 mm: one closed loop with no
    step above eps, every point on the analytic circle (the paraboloid's level z = 0) to
    1e-12 m, as long as the circle; the unseeded eps gives the same loop within its own
    accuracy (cell averages, about eps^2 / R)."""
    x = np.linspace(-0.1, 0.1, 41)
    X, Y = np.meshgrid(x, x)
    plane = BezierNetwork.from_grid(np.stack([X, Y, 0 * X], -1))
    par = BezierNetwork.from_grid(np.stack([X, Y, (X ** 2 + Y ** 2) / 0.4 - 0.01], -1))
    eps = 1e-5
    I = intersect(par, plane, eps, seed_eps=1e-4)
    r0 = math.sqrt(0.01 * 0.4)
    assert len(I.loops) == 1
    lp = I.loops[0]
    assert lp.max_gap <= eps
    assert np.abs(np.hypot(lp.xyz[:, 0], lp.xyz[:, 1]) - r0).max() < 1e-12
    assert np.abs(lp.xyz[:, 2]).max() < 1e-12
    assert abs(lp.length - 2 * math.pi * r0) < 1e-6 * r0
    fine = intersect(par, plane, eps).loops[0]
    assert abs(fine.length - lp.length) < 1e-3 * r0
    assert np.abs(np.hypot(fine.xyz[:, 0], fine.xyz[:, 1]) - r0).max() < 1e-8


def test_a_fine_eps_plan_is_seeded_and_matches_the_full_subdivision():
    """eps = 0.01 mm with the default seed_eps (0.1 mm: the boxes subdivided to 0.1 mm, the
    loops followed to eps) against the subdivision all the way to eps (seed_eps = eps), on the
    crater of known depth: the same layers and loops; loop lengths equal to 1e-6 relative (both
    lie on the curve, Gauss-Newton; a polyline falls short of the curve by gap^2 / (24 R^2),
    3e-7 for the subdivision's gaps of up to 2.5 eps on radii >= 9 mm); every subdivided point
    within eps of the seeded loop (no stretch missed); the seeded loop's steps <= eps; the
    beads' clipped ends equal to 1e-4 of a grid step.
    """
    grid = _crater_grid(0.010)
    eps = 1e-5
    seeded = plan_weld(grid, WeldParameters(eps=eps, erosion_threshold=2e-4))
    full = plan_weld(grid, WeldParameters(eps=eps, seed_eps=eps, erosion_threshold=2e-4))
    assert len(seeded.layers) == len(full.layers) == 4
    for a, b in zip(seeded.layers, full.layers):
        assert len(a.boundary.loops) == len(b.boundary.loops) == 1
        la, lb = a.boundary.loops[0], b.boundary.loops[0]
        assert abs(la.length - lb.length) < 1e-6 * lb.length
        assert la.max_gap <= eps
        assert cKDTree(la.xyz).query(lb.xyz)[0].max() <= eps
        ends_a = np.array([bead.uv[[0, -1]] for bead in a.beads])
        ends_b = np.array([bead.uv[[0, -1]] for bead in b.beads])
        assert ends_a.shape == ends_b.shape and np.abs(ends_a - ends_b).max() < 1e-4


@pytest.mark.parametrize('factor, unit', [(1e3, 'millimetres'), (1e6, 'micrometres')])
def test_a_grid_in_the_wrong_unit_is_refused_at_once_with_the_unit(factor, unit):
    """The default grid x1000 planned for 190 s and 2.2 GB before a point count stopped it."""
    import time

    from roboturb_sim.blade import blade_grid
    grid = blade_grid() * factor
    t0 = time.perf_counter()
    with pytest.raises(PlanError, match=f'is it in {unit}\\? grids are in metres'):
        plan_weld(grid)
    assert time.perf_counter() - t0 < 1.0


def test_a_plan_stops_at_its_budget_and_when_cancelled_naming_where():
    """Budgets are checked between stages, layers, paths and chunks of the subdivision."""
    from roboturb_msgs_py.budget import Budget, Stopped
    from roboturb_sim.blade import blade_grid
    grid = blade_grid()
    with pytest.raises(Stopped, match='plan stopped at .*above its budget of 0 s') as e:
        plan_weld(grid, budget=Budget('plan', seconds=0.0))
    assert not e.value.cancelled
    calls = []

    def cancel_at_the_third_check() -> bool:
        calls.append(1)
        return len(calls) >= 3
    with pytest.raises(Stopped, match='plan cancelled at ') as e:
        plan_weld(grid, budget=Budget('plan', cancelled=cancel_at_the_third_check))
    assert e.value.cancelled and len(calls) >= 3        # (the pool's chunks check at once)
    with pytest.raises(Stopped, match='memory grew by .* above its budget of 0 MiB'):
        b = Budget('plan', memory_bytes=0)
        b.resident_at_start -= 1 << 20          # as if 1 MiB had been allocated since
        plan_weld(grid, budget=b)


def test_the_intersection_bound_follows_the_surfaces_size():
    from roboturb_planner.intersection import MAX_POINTS, max_points_for
    from roboturb_sim.blade import blade_grid
    S = BezierNetwork.from_grid(blade_grid())
    n = max_points_for(S, 1e-4)
    pts = S.nets.reshape(-1, 3)
    span = np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))
    assert n == int(400 * span / 1e-4) and 1e6 < n < 2e6     # 0.34 m: 1.3 M points
    assert max_points_for(S, 1e-9) == MAX_POINTS


def test_the_points_cut_out_of_loops_reach_the_plan_markers():
    """Without the curvature filter and the smoothing (the chapter-7 set-up) the offsets of
    the scanned blade grow loops that §2.5 cuts: the plan result carries the cut points on the
    eroded surface, one piece or more per loop, and the plan markers show them as POINTS in
    their own namespace (none when nothing is cut)."""
    from std_msgs.msg import Header
    from visualization_msgs.msg import Marker

    from roboturb_msgs_py.names import NS_LOOPS_CUT
    from roboturb_planner.planner_node import markers
    from roboturb_sim.blade import blade_grid
    r = plan_weld(blade_grid(), WeldParameters(dc=0.02, path_direction='v', curvature_window=0.0,
                                               smooth_window=0.0))
    cut = r.loops_cut_xyz
    assert r.figures['path_loops_cut'] > 0 and len(cut) >= r.figures['path_loops_cut']
    d, _ = cKDTree(r.eroded.points(*np.array(np.meshgrid(
        np.linspace(0, r.eroded.domain()[0], 400),
        np.linspace(0, r.eroded.domain()[1], 400))).reshape(2, -1))).query(cut)
    assert d.max() < 2e-3                                   # on the eroded surface
    m = [x for x in markers(r.plan, Header(), cut).markers if x.ns == NS_LOOPS_CUT]
    assert len(m) == 1 and m[0].type == Marker.POINTS
    assert np.allclose([(p.x, p.y, p.z) for p in m[0].points], cut)
    assert not [x for x in markers(r.plan, Header()).markers if x.ns == NS_LOOPS_CUT]


def test_a_boundary_loop_of_one_point_leaves_the_contour_strictly_timed():
    """A degenerate boundary loop (one (u, v) point closed on itself: what a fine, noisy scan's
    speck of erosion gives) between two real ones is sampled once: the contour's times strictly
    increase (the IK refuses equal times: 'times not strictly increasing', seen on the default
    blade scanned every 1 mm)."""
    from types import SimpleNamespace

    from roboturb_planner.weld_plan import TimingSettings, contour_samples
    S = BezierNetwork.from_grid(_plane())
    a = np.linspace(0.0, 2 * np.pi, 40, endpoint=False)
    ring = np.stack([0.5 + 0.2 * np.cos(a), 0.5 + 0.2 * np.sin(a)], 1)
    loops = [SimpleNamespace(uv=ring), SimpleNamespace(uv=np.array([[0.2, 0.2]])),
             SimpleNamespace(uv=ring * 0.5 + 0.1)]
    plan = contour_samples(S, loops, np.array([0.0, 0.0, 1.0]), TimingSettings(),
                           np.array([1.0, 0.0, 0.0]))
    assert np.all(np.diff(plan['t']) > 0.0)
    P = np.stack([plan['x'], plan['y'], plan['z']], 1)
    assert np.linalg.norm(np.diff(P, axis=0), axis=1).min() > 0.0
    speck = S.points(np.array([0.2]), np.array([0.2]))[0]
    assert np.linalg.norm(P - speck, axis=1).min() < 1e-7      # still visited (float32 plan)


def _polygon_area(xy: np.ndarray) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_the_default_blade_scanned_every_2_mm_keeps_its_erosion_boundary():
    """At 2 mm the erosion's boundary has pinches (parts of the curve nearer than 3 eps): it is
    neither star-shaped nor walked round from neighbour to neighbour, and was dropped without a
    word (the plan's contour went round an 8 mm speck). Its area is the grid's own: the nodes
    deeper than the erosion threshold below the reference, one cell each (0.25 % here)."""
    from roboturb_sim.blade import BladeSpec, blade_grid
    p = WeldParameters()
    spacing = 0.002
    grid = blade_grid(BladeSpec(spacing=spacing))
    r = plan_weld(grid, p)
    assert not [w for w in r.warnings if 'do not close' in w], r.warnings
    m, n = grid.shape[:2]
    uu, vv = np.meshgrid(np.arange(n, dtype=float), np.arange(m, dtype=float))
    depth = (r.reference.points(uu.ravel(), vv.ravel()) - grid.reshape(-1, 3)) @ r.z
    nodes_area = float((depth > p.erosion_threshold).sum()) * spacing ** 2
    loop = r.boundary.loops[0]
    assert loop.length > 0.5
    assert _polygon_area(loop.xyz[:, :2]) == pytest.approx(nodes_area, rel=0.03)
    assert loop.max_gap <= 3 * p.eps
    # the second loop, a pit 8 mm round (2.6 mm across), is under min_contour_loop: the
    # contour goes round the boundary alone, and the warning says what it left out and where
    short = [lp for lp in r.boundary.loops if lp.length < p.min_contour_loop]
    assert len(short) == 1 and len(r.boundary.loops) == 2
    said = [w for w in r.warnings if 'the contour leaves out 1 of the 2 erosion loops' in w]
    assert said and f'{short[0].length * 1e3:.1f} mm' in said[0], r.warnings
    contour = r.plan[r.plan['layer'] == 0]
    P = np.stack([contour['x'], contour['y'], contour['z']], 1).astype(float)
    assert cKDTree(loop.xyz).query(P)[0].max() < 1e-3      # the boundary 0.5 mm below
    assert cKDTree(short[0].xyz).query(P)[0].min() > 1e-3     # 1.3 mm: not traced
    assert np.linalg.norm(np.diff(P, axis=0), axis=1).sum() == pytest.approx(loop.length,
                                                                             rel=0.01)


def test_a_pinched_loop_is_ordered_once_round_and_an_open_curve_is_reported():
    """Two 5 mm circles joined by a neck whose sides are 0.2 mm apart (nearer than 3 eps =
    0.3 mm: one component, not star-shaped about its centre): ordered round its whole length.
    An open arc is no loop: it is left out and reported."""
    from roboturb_planner.intersection import order_loops
    eps, h = 1e-4, 5e-5                    # points every 0.05 mm along the curve
    R, gap, neck = 0.005, 0.0002, 0.006
    cx = neck / 2 + math.sqrt(R ** 2 - (gap / 2) ** 2)
    a0 = math.asin(gap / 2 / R)
    arc = np.linspace(-math.pi + a0, math.pi - a0, int(2 * math.pi * R / h))
    right = np.stack([cx + R * np.cos(arc), R * np.sin(arc)], 1)
    x = np.linspace(neck / 2, -neck / 2, int(neck / h))
    top = np.stack([x, np.full_like(x, gap / 2)], 1)
    left = right[::-1] * [-1.0, 1.0]
    curve = np.vstack([right, top, left, top[::-1] * [1.0, -1.0]])
    length = 2 * (2 * math.pi - 2 * a0) * R + 2 * neck
    xyz = np.column_stack([curve, np.zeros(len(curve))])
    unclosed = []
    loops = order_loops(xyz, curve, curve, eps, unclosed=unclosed)
    assert len(loops) == 1 and not unclosed
    assert loops[0].length == pytest.approx(length, rel=0.01)
    assert loops[0].max_gap <= 3 * eps
    assert len(loops[0].xyz) >= 0.95 * len(np.unique(np.floor(xyz / eps), axis=0))
    open_arc = right[: len(right) // 2]
    xyz = np.column_stack([open_arc, np.zeros(len(open_arc))])
    assert order_loops(xyz, open_arc, open_arc, eps, unclosed=unclosed) == []
    assert len(unclosed) == 1 and unclosed[0][0] > 100
