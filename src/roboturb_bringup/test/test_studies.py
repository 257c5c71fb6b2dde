"""`ros2 run roboturb_bringup studies`: every study's figures and numbers, the seeds' stated
results read back from what it wrote (issue: the seeds' studies reproduced)."""

import csv
import json
import subprocess
import time

import numpy as np
import pytest

from roboturb_msgs_py.figure_files import read_axes_labels, unlabelled
from roboturb_msgs_py.processes import find_executable

EXPECTED = {
    'janus': [f'fig_5_{k:02d}_gravity_1s.png' for k in range(1, 7)]
    + [f'fig_5_{k:02d}_gravity_50s.png' for k in range(8, 14)]
    + ['fig_5_07_gravity_1s_xy.png', 'fig_5_14_gravity_50s_xy.png',
       'fig_5_01-5_07_gravity_1s.csv', 'fig_5_08-5_14_gravity_50s.csv',
       'fig_5_15-5_20_step_10_10.csv', 'fig_5_21-5_26_step_90_0.csv']
    + [f'fig_5_{15 + k}_step_10_10_{n}.png' for k, n in enumerate(
        ['q1', 'q2', 'qd1', 'qd2', 'u1', 'u2'])]
    + [f'fig_5_{21 + k}_step_90_0_{n}.png' for k, n in enumerate(
        ['q1', 'q2', 'qd1', 'qd2', 'u1', 'u2'])],
    'fourbar': ['fig_6_04_fourbar_gain.png', 'fig_6_04_fourbar_gain.csv'],
    'redundancy': ['ch3_redundancy_closed_laps.png', 'ch3_redundancy_closed_laps.csv'],
    'singularities': ['app_b_singular_families.png', 'app_b_singular_configurations.png',
                      'app_b_singularities.csv', 'app_b_det_check.csv'],
    'layers': [f'fig_2_{16 + k}_layer_{k}.png' for k in range(1, 7)]
    + ['fig_2_23_layer_boundaries.png', 'fig_2_23_layer_boundaries.csv',
       'fig_2_17-2_22_beads.csv', 'fig_2_24_loop_appears.png',
       'fig_2_25_paths_with_and_without_removal.png', 'fig_2_26_points_eliminated.png',
       'fig_2_24-2_26_paths.csv'],
    'force': ['seed002_eq_1-6_impedance_1dof.png', 'seed002_eq_1-6_impedance_1dof.csv',
              'seed002_eq_24-29_hybrid_floor.png', 'seed002_eq_24-29_hybrid_floor.csv'],
    'bent_torch': ['outcomes.png', 'outcomes.csv'],
}


@pytest.fixture(scope='module')
def studies(tmp_path_factory):
    out = tmp_path_factory.mktemp('studies')
    t0 = time.monotonic()
    p = subprocess.run([find_executable('roboturb_bringup', 'studies'), '--out', str(out)],
                       capture_output=True, text=True, timeout=600)
    wall = time.monotonic() - t0
    assert p.returncode == 0, p.stderr[-3000:]
    return out, json.loads((out / 'summary.json').read_text()), wall


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_every_figure_is_written_in_under_five_minutes(studies):
    out, summary, wall = studies
    assert wall < 300
    for name, files in EXPECTED.items():
        missing = [f for f in files if not (out / name / f).is_file()]
        assert not missing, f'{name}: {missing}'
        assert all((out / name / f).stat().st_size > 1000 for f in files if f.endswith('.png'))
    assert set(summary) == set(EXPECTED)


def test_every_axis_of_every_figure_says_its_quantity_and_unit(studies):
    out, _, _ = studies
    pngs = sorted(out.rglob('*.png'))
    assert len(pngs) >= 40
    faults = [f'{png.relative_to(out)}: {f}' for png in pngs
              for f in unlabelled(read_axes_labels(png))]
    assert not faults, '\n'.join(faults)


def test_janus_results_are_the_seeds(studies):
    _, s, _ = studies
    j = s['janus']
    assert abs(j['eq_3_20_10_10_settling_s'] - 25.0) <= 2.0
    assert j['eq_3_20_10_10_overshoot_pct'] == 0.0 and j['eq_3_20_90_0_overshoot_pct'] == 0.0
    assert j['eq_3_17_10_10_overshoot_pct'] > 10 * j['designed_overshoot_pct']
    assert 13.0 < j['energy_order_ratio_T_over_T2'] < 19.0     # RK4: 2^4
    assert j['gravity_1s_reach_m'] == pytest.approx(0.425, abs=1e-9)   # a1 + a2


def test_eq_3_20_is_the_overdamped_linear_error_dynamics(studies):
    """Eq. 3.20 at gains designed for unit inertia: D e'' + Kd e' + Kp e = 0 has zeta > 1 on
    both joints (no overshoot), and the simulated steps settle when the linear model frozen at
    the reference does; at (90°, 0°) only without gravity, whose value held over a sample
    (T = 0.01 s) shortens the tail."""
    _, s, _ = studies
    j = s['janus']
    for tag in ('10_10', '90_0'):
        assert min(j[f'eq_3_20_{tag}_damping_ratio']) > 1.0
    assert j['eq_3_20_10_10_settling_s'] == pytest.approx(j['eq_3_20_10_10_linear_settling_s'],
                                                           abs=0.3)
    assert j['eq_3_20_90_0_settling_s_without_gravity'] == pytest.approx(
        j['eq_3_20_90_0_linear_settling_s'], abs=0.1)
    assert j['eq_3_20_10_10_linear_settling_s'] == pytest.approx(
        j['eq_3_20_slow_pole_settling_s'], abs=0.5)


def test_janus_csv_holds_the_plotted_numbers(studies):
    out, _, _ = studies
    rows = _rows(out / 'janus' / 'fig_5_15-5_20_step_10_10.csv')
    t = np.array([float(r['t']) for r in rows])
    assert t[0] == 0.0 and t[-1] == pytest.approx(50.0) and np.allclose(np.diff(t), 0.01)
    q = np.array([float(r['eq_3_20_q_1']) for r in rows])
    assert q[-1] == pytest.approx(np.radians(10.0), rel=5e-3)


def test_fig_6_4_best_gain_and_bound(studies):
    _, s, _ = studies
    f = s['fourbar']
    assert f['fourbar_general_best_K_2_iterations'] == 100.0           # K = 1/dt
    assert 200.0 <= f['fourbar_general_stable_up_to_K'] < 204.0         # K dt = 2
    assert f['fourbar_max_closure_at_1_over_dt'] < 1e-14                 # parallelogram: exact


def test_redundancy_drift_against_davies(studies):
    out, s, _ = studies
    r = s['redundancy']
    assert r['davies_drift_per_lap'] < 1e-9
    for m in ('task_priority', 'decomposition', 'extended_jacobian_scaled'):
        assert r[f'{m}_drift_per_lap'] < 1e-9
    assert r['extended_jacobian_failed_at'] >= 0
    for m in ('pinv', 'task_priority_robust', 'dls', 'weighted_dls'):
        assert r[f'{m}_drift_per_lap'] > 1e-4
    rows = {x['method']: x for x in _rows(out / 'redundancy' / 'ch3_redundancy_closed_laps.csv')}
    assert float(rows['davies']['us_per_point']) < float(rows['pinv']['us_per_point'])


def test_appendix_b_singularities(studies):
    out, s, _ = studies
    a = s['singularities']
    assert a['det_closed_form_max_error'] < 1e-14
    assert a['shoulder_robot_singular_everywhere'] is True
    assert a['elbow_robot_singular_points'] >= 1 and a['wrist_robot_singular_points'] >= 2
    assert a['robot_singular_sigma_min_max'] < 1e-10
    rows = _rows(out / 'singularities' / 'app_b_singularities.csv')
    elbow = [r for r in rows if r['family'] == 'elbow']
    assert [round(float(r['joint_3']), 9) for r in elbow] == [0.0]


def test_layers_and_loops(studies):
    out, s, _ = studies
    lay = s['layers']
    assert lay['layers'] == 6
    assert [lay[f'layer_{k}_beads'] for k in range(1, 7)] == sorted(
        [lay[f'layer_{k}_beads'] for k in range(1, 7)], reverse=True)
    assert lay['loops_0_paths_with_loops'] > 0 and lay['loops_0_cut'] == 0     # loops form
    assert lay['loops_1_paths_with_loops'] == 0 and lay['loops_1_cut'] > 0     # §2.5 cuts them
    assert lay['loops_2_cut'] == 0                                  # smoothing hides them
    # Fig. 2.23 draws the computed curves: many points per boundary, closed
    rows = _rows(out / 'layers' / 'fig_2_23_layer_boundaries.csv')
    for k in range(1, 7):
        pts = np.array([[float(r[c]) for c in 'xyz'] for r in rows
                        if r['layer'] == str(k) and r['loop'] == '0'])
        assert len(pts) > 50
        assert np.linalg.norm(pts[0] - pts[-1]) < 2e-3


def test_force_control_studies(studies):
    """Eq. 6's overshoot, eq. 3b's static deflection F / k_d; the hybrid law (eq. 24-29) with
    5 N on a floor while sliding 20 mm: the integral law leaves no force offset; with the force
    error integrated in the task space the tangent settles on its reference, with eq. 28's
    joint-space integral the posture change leaves a steady tangential error of millimetres;
    the tip never leaves the floor after its first sample (which starts on it)."""
    _, s, _ = studies
    f = s['force']
    assert f['law4_zeta_0.7_overshoot_pct'] == pytest.approx(4.6, abs=0.05)   # eq. 6
    assert f['law4_zeta_1.0_overshoot_pct'] < 1e-6
    assert f['law3b_steady_state_m'] == pytest.approx(f['law3b_expected_m'], rel=1e-6)
    assert f['hybrid_task_force_error_N'] < 0.05 and f['hybrid_joint_force_error_N'] < 0.05
    assert f['hybrid_task_tangent_error_m'] < 1e-4
    assert 1e-3 < f['hybrid_joint_tangent_error_m'] < 5e-3
    for law in ('task', 'joint'):
        assert f[f'hybrid_{law}_time_out_of_contact_s'] <= 2e-4 * (1 + 1e-9)


def test_unknown_study_is_refused():
    p = subprocess.run([find_executable('roboturb_bringup', 'studies'), 'nonsense'],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and 'unknown studies' in p.stderr


def test_a_study_run_alone_writes_what_it_writes_beside_the_others(studies, tmp_path):
    """The fixture runs the studies two at a time, each in a process of its own; the layers
    study run alone on one job writes the same tables to the byte."""
    out, _, _ = studies
    p = subprocess.run([find_executable('roboturb_bringup', 'studies'), '--out', str(tmp_path),
                        '--jobs', '1', 'layers'], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    tables = sorted((out / 'layers').glob('*.csv'))
    assert tables
    for f in tables:
        assert (tmp_path / 'layers' / f.name).read_bytes() == f.read_bytes(), f.name


def test_a_job_count_below_one_is_refused():
    p = subprocess.run([find_executable('roboturb_bringup', 'studies'), '--jobs', '0'],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and 'jobs must be 1 or more' in p.stderr


def test_a_bent_torch_holds_two_walls_at_once_where_one_pair_stopped(studies):
    """Issue 25's case: the straight torch solves every layer of the default plan in the
    default channel; bent 30 degrees off joint 7, with the torch free about its axis, no layer
    stops where two walls need the collision chain at once any more (14 of 28 did with one
    pair at a time): the two-pair network holds them. Each outcome is a row of outcomes.csv,
    with the point and the solver's own words."""
    out, s, _ = studies
    b = s['bent_torch']
    assert b['straight_axis_free_solved'] == b['layers'] == 7
    assert b['bent_axis_free_two_walls'] == 0 and b['bent_axis_free_layers'] == 28
    rows = _rows(out / 'bent_torch' / 'outcomes.csv')
    assert not [r for r in rows if r['task'] == 'axis free' and r['outcome'] == 'two walls']
    solved = [r for r in rows if r['outcome'] == 'solved']
    assert solved and all('two walls on' in r['reason_or_held'] for r in solved)
