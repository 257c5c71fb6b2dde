"""The chapter-3 redundancy resolutions (seed 001, eq. 3.25-3.40) against the Davies solver on
one closed path repeated three times."""

import numpy as np
import pytest

from roboturb_bringup.studies.baselines import CYCLIC, METHODS, ClassicIK, null_vector, pose_error
from roboturb_bringup.studies.redundancy import closed_lap_poses, compare_on_closed_laps, lap_drift
from roboturb_ik.roboturb import RoboturbIK

POINTS = 200


@pytest.fixture(scope='module')
def rows():
    return {r['method']: r for r in compare_on_closed_laps(RoboturbIK(), METHODS, POINTS, 3)}


def test_davies_is_repeatable_to_rounding(rows):
    d = rows['davies']
    assert d['drift_per_lap'] < 1e-9 and d['repeatability'] < 1e-9
    assert d['max_pose_error'] < 1e-9


@pytest.mark.parametrize('method', [m for m in METHODS if m != 'extended_jacobian'])
def test_every_method_follows_the_path(rows, method):
    r = rows[method]
    assert r['failed_at'] == -1
    assert r['max_pose_error'] < 1e-9


@pytest.mark.parametrize('method', ['task_priority', 'decomposition'])
def test_methods_with_the_rail_rule_as_a_posture_task_equal_the_davies_solution(rows, method):
    """Eq. 3.29 and 3.34-3.35 with the secondary task of eq. 7.1 solve the same 7 equations as
    the Davies solver's free mode: the same joints (to the iteration tolerance), no drift."""
    r = rows[method]
    assert r['from_davies'] < 1e-8
    assert r['drift_per_lap'] < 1e-9


@pytest.mark.parametrize('method', ['pinv', 'task_priority_robust', 'dls', 'weighted_dls'])
def test_rate_level_methods_drift_from_lap_to_lap(rows, method):
    """The minimum-norm family (eq. 3.25, 3.30, 3.32, 3.33) is not integrable: after a closed
    lap the joints are elsewhere, by far more than the Davies solver's rounding."""
    r = rows[method]
    assert r['drift_per_lap'] > 1e-4 > 1e5 * max(rows['davies']['drift_per_lap'], 1e-15)
    assert r['from_davies'] > 1e-2


def test_extended_jacobian_as_printed_meets_its_algorithmic_singularity(rows):
    """With h(q) = sum q_i^2 held at its start (eq. 3.40) the step matrix [J; 2 q^T] is
    singular where the self-motion n is tangent to the sphere h = h_0 (n . 2q = 0): the
    algorithmic singularity of §3.6.2, not a singularity of J. The lap's start is near one
    (|cos(n, 2q)| = 0.07) and fails at once; the model's initial posture is farther from it
    and gets farther along the same lap before failing."""
    r = rows['extended_jacobian']
    assert r['failed_at'] >= 0 and 'tangent' in r['reason']
    c = ClassicIK(RoboturbIK(), 'extended_jacobian')
    q_start, q_last = rows['davies']['q'][0], r['q'][-1]
    c.h0 = float(q_start @ q_start)
    assert c.tangency(q_last) < 0.1
    J, _ = c.jacobian(q_last)
    assert np.linalg.cond(np.vstack([J, 2 * q_last])) > 3 * np.linalg.cond(J)
    assert np.linalg.cond(J) < 100
    q0 = np.array(c.ik.model.data['initial'])
    assert c.tangency(q0) > 2 * c.tangency(q_last)
    poses = closed_lap_poses(c.ik.tool_pose(q0), POINTS, 1)
    farther = c.solve(poses, q0)
    assert farther.failed_at is not None and farther.failed_at > r['failed_at']


def _along_self_motion(c: ClassicIK, q: np.ndarray, eps: float) -> np.ndarray:
    """q moved by eps along its unit self-motion, then back onto q's pose by pseudoinverse
    Newton steps (the move is exact to O(eps^3) along the self-motion manifold)."""
    T = c.jacobian(q)[1]
    n = null_vector(c.jacobian(q)[0])
    x = q + eps * n / np.linalg.norm(n)
    for _ in range(20):
        J, Tt = c.jacobian(x)
        x = x + np.linalg.pinv(J) @ pose_error(T, Tt)
    return x


def test_scaled_extended_jacobian_tracks_a_minimum_of_its_criterion(rows):
    """Eq. 3.36-3.39 with h = n^T grad w (w the joint-range criterion, dimensionless): every
    solved posture is a minimum of w along its own self-motion, checked by moving along the
    self-motion manifold itself (central differences, eps = 1e-3), where the Davies solver's
    posture (the rail rule) is not stationary."""
    r = rows['extended_jacobian_scaled']
    c = ClassicIK(RoboturbIK(), 'extended_jacobian_scaled')

    def w(q):
        return 0.5 * float(np.sum(((q - c.q_mid) / c.q_range) ** 2))

    eps = 1e-3
    for k in (0, 77, POINTS + 150):
        q = r['q'][k]
        wp, wm = w(_along_self_motion(c, q, eps)), w(_along_self_motion(c, q, -eps))
        assert abs(wp - wm) / (2 * eps) < 1e-7                      # stationary: O(eps^2)
        assert min(wp, wm) - w(q) > 1e-9                            # and a minimum
    qd = rows['davies']['q'][77]
    slope = (w(_along_self_motion(c, qd, eps)) - w(_along_self_motion(c, qd, -eps))) / (2 * eps)
    assert abs(slope) > 1e-4


def test_task_priority_keeps_the_rail_on_its_rule():
    ik = RoboturbIK()
    q0 = np.array(ik.model.data['initial'])
    poses = closed_lap_poses(ik.tool_pose(q0), 50, 1)
    r = ClassicIK(ik, 'task_priority').solve(poses, q0)
    d = ik.settings.long_axis
    p0 = ik.tool_pose(q0)[:3, 3]
    s_goal = q0[0] + (poses[:, :3, 3] - p0) @ d
    assert np.abs(r.q[:, 0] - s_goal).max() < 1e-12


def test_lap_drift_measures_what_it_says():
    q = np.zeros((6, 2))
    q[3:, 1] = [0.0, 1e-3, 0.0]
    d = lap_drift(q, 3)
    assert d['drift_per_lap'] == pytest.approx(1e-3) and d['repeatability'] == pytest.approx(1e-3)


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match='method must be one of'):
        ClassicIK(RoboturbIK(), 'jacobian_transpose')


def test_cyclic_list_is_what_the_study_measures(rows):
    for m in CYCLIC:
        if rows[m]['failed_at'] == -1:
            assert rows[m]['drift_per_lap'] < 1e-9
