"""The plan of the embedded default blade (issue 3 acceptance on the default data)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from roboturb_msgs_py.layout import KIND_RETURN, KIND_WELD
from roboturb_planner.layers import inside
from roboturb_planner.planner import WeldParameters, plan_weld
from roboturb_sim.blade import BladeSpec, blade_grid


@pytest.fixture(scope='module')
def result():
    return plan_weld(blade_grid())


def test_layer_1_covers_the_region_and_stays_inside_the_boundary(result):
    p = WeldParameters()
    assert result.layer_figures[0]['coverage_pct'] >= 95.0
    layer = result.layers[0]
    S = result.eroded
    loops = np.vstack([lp.xyz for lp in layer.loops])
    tree = cKDTree(loops)
    for bead in layer.beads:
        ins = inside(layer.loops, bead.uv)
        out = bead.uv[~ins]
        if len(out):       # only the ends, on the boundary within eps
            d, _ = tree.query(S.points(*out.T) + p.erosion_threshold * result.z)
            assert d.max() <= p.eps
    assert sum(len(b.uv) for b in layer.beads) > 1000


def test_weld_speed_returns_and_times(result):
    plan = result.plan
    p = WeldParameters()
    for k in range(0, len(result.layers) + 1):
        t = plan['t'][plan['layer'] == k]
        assert np.all(np.diff(t) > 0), f'layer {k}: t not strictly increasing'
    L1 = plan[plan['layer'] == 1]
    P = np.stack([L1['x'], L1['y'], L1['z']], axis=1).astype(float)
    beads = np.unique(L1['bead'])
    assert len(beads) == result.layer_figures[0]['beads']
    for b in beads:
        w = np.flatnonzero((L1['bead'] == b) & (L1['kind'] == KIND_WELD))
        r = np.flatnonzero((L1['bead'] == b) & (L1['kind'] == KIND_RETURN))
        assert np.all(np.diff(w) == 1) and np.all(np.diff(r) == 1)
        v = np.linalg.norm(np.diff(P[w], axis=0), axis=1) / np.diff(L1['t'][w])
        np.testing.assert_allclose(v, p.weld_speed, rtol=0.01)
        np.testing.assert_array_equal(P[r], P[w][::-1])          # the return retraces it
        tw = np.stack([L1['tx'], L1['ty'], L1['tz']], axis=1)
        np.testing.assert_array_equal(tw[r], tw[w][::-1])        # with the weld's directions
    n = np.stack([L1['nx'], L1['ny'], L1['nz']], axis=1).astype(float)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-6)
    assert np.all(n[:, 2] < -0.7)                 # the torch points down, into the blade


def test_default_plan_figures(result):
    f = result.figures
    assert f['layers'] == 6 and f['boundary_loops'] == 1
    assert f['boundary_closure_gap_m'] <= 3 * WeldParameters().eps
    assert f['boundary_max_step_m'] <= 3 * WeldParameters().eps
    assert max(f['boundary_dev_eroded_m'], f['boundary_dev_reference_m']) <= 1e-6
    # the cavity against the generator's exact crater (noiseless, 1 mm sampling): measured 6.3 %
    # above it (the planner integrates between C2 Bezier patches of a 5 mm grid with 0.05 mm
    # noise and 40 pits the grid cannot resolve); bound 8 %
    import dataclasses
    spec = BladeSpec(spacing=0.001)
    eroded = blade_grid(spec, noiseless=True)
    sound = blade_grid(dataclasses.replace(spec, crater_depth=0.0, pit_depth=0.0), noiseless=True)
    depth = np.linalg.norm(eroded - sound, axis=2)
    truth = float((depth * (depth > WeldParameters().erosion_threshold)).sum()) * 1e-6
    assert abs(f['cavity_volume_m3'] - truth) <= 0.08 * truth
    # ceil(16 / 3) = 6 layers of 3 mm over-fill a 16 mm crater: more is deposited than removed
    assert f['deposited_volume_m3'] >= f['cavity_volume_m3']
