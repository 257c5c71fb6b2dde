"""Singularities of the Roboturb by reciprocal screws (seed 001, Appendix B, eq. B.1-B.2)."""

import math

import numpy as np
import pytest

from roboturb_bringup.studies.reciprocal_screws import (
    ReciprocalScrewAnalysis,
    joint_screws,
    reciprocal_wrench,
)
from roboturb_ik.network import KinematicNetwork
from roboturb_ik.roboturb import RoboturbIK

IK = RoboturbIK()
M = IK.model
NET = KinematicNetwork(M.joints, M.root, np.zeros(7))
A = ReciprocalScrewAnalysis(NET, ['joint_1'])
A1, A2 = M.data['lengths']['a1'], M.data['lengths']['a2']
Q0 = np.array(M.data['initial'], float)


def sigma_min(q):
    return np.linalg.svd(joint_screws(NET, q), compute_uv=False)[-1]


def test_det_j_sub_has_the_closed_form():
    """det J_sub = a1 a2 cos q6 sin q4 (a1 cos q3 + a2 cos(q3 + q4)) (by hand, as eq. B.5)."""
    rng = np.random.default_rng(3)
    for q in rng.uniform(-2.5, 2.5, (50, 7)):
        ref = A1 * A2 * math.cos(q[5]) * math.sin(q[3]) * (A1 * math.cos(q[2])
                                                         + A2 * math.cos(q[2] + q[3]))
        assert A.det_sub(q) == pytest.approx(ref, abs=1e-14)


def test_screws_are_the_jacobian_at_the_origin():
    """v_O of a revolute screw is p x w: the velocity of the base origin's point of the body,
    checked by finite differences of the tool pose moved to the origin."""
    q = Q0 + 0.1
    S = joint_screws(NET, q)
    T = IK.tool_pose(q)
    h = 1e-7
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        T2 = IK.tool_pose(q + dq)
        v_tool = (T2[:3, 3] - T[:3, 3]) / h
        w = S[:3, j]
        v_origin = v_tool - np.cross(w, T[:3, 3])     # v_O = v_p - w x p
        np.testing.assert_allclose(v_origin, S[3:, j], atol=1e-6)


def test_reciprocal_wrench_annihilates_the_sub_screws():
    q = Q0.copy()
    q[3] = 0.0                                       # elbow family
    S = joint_screws(NET, q)[:, 1:]
    W = reciprocal_wrench(S)
    assert np.abs(W @ S).max() < 1e-12 and np.linalg.norm(W) == pytest.approx(1.0)


def test_elbow_family_is_singular_for_the_robot_only_with_the_arm_across_the_rail():
    """sin q4 = 0: W_recip is a force along the shoulder-wrist line; the rail (along y) is
    reciprocal to it only when that line is perpendicular to y, sin q3 = 0 (eq. B.2)."""
    q = Q0.copy()
    q[3] = 0.0
    pts, always = A.robot_singularities(q, 3, 2, -2.6, 2.6, 'elbow', samples=61)
    assert not always
    assert [round(p.q[2], 9) for p in pts] == [0.0]
    assert pts[0].sigma_min_full < 1e-10
    assert sigma_min(q) > 0.05                       # elsewhere on the family the rail helps


def test_shoulder_family_is_singular_for_the_robot_everywhere():
    """a1 cos q3 + a2 cos(q3 + q4) = 0 (solved by hand for q3): W_recip . $_rail = 0 and the
    whole 6 x 7 Jacobian loses rank, for any other joint values."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(-1.2, 1.2, 7)
        # a1 c3 + a2 (c3 c4 - s3 s4) = 0  ->  tan q3 = (a1 + a2 c4) / (a2 s4)
        q[2] = math.atan2(A1 + A2 * math.cos(q[3]), A2 * math.sin(q[3]))
        p = A.analyse(q)
        assert abs(p.redundant_products[0]) < 1e-12
        assert p.sigma_min_full < 1e-12


def test_wrist_family_is_restored_by_the_rail_in_general():
    q = Q0.copy()
    q[5] = math.pi / 2
    p = A.analyse(q)
    assert abs(A.det_sub(q)) < 1e-15
    assert abs(p.redundant_products[0]) > 0.1 and not p.robot_singular
    assert p.sigma_min_full > 0.01
    pts, _ = A.robot_singularities(q, 5, 4, -3.0, 3.0, 'wrist', samples=61)
    # with joint_5 at +-pi/2 the wrist loses the rotation the rail cannot give
    assert sorted(round(p.q[4], 9) for p in pts) == [round(-math.pi / 2, 9),
                                                     round(math.pi / 2, 9)]
    assert all(p.sigma_min_full < 1e-10 for p in pts)


def test_bad_redundant_joint_names_are_refused():
    with pytest.raises(ValueError, match='unknown redundant joints'):
        ReciprocalScrewAnalysis(NET, ['rail'])
    with pytest.raises(ValueError, match='J_sub needs 6 joints'):
        ReciprocalScrewAnalysis(NET, ['joint_1', 'joint_2'])
