"""Screws, Rodrigues displacements, forward kinematics by successive screws (seed 001, App. A)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from roboturb_description.transforms import (
    rodrigues,
    rodrigues_batch,
    rot_x,
    rot_y,
    rot_z,
    rxyz_angles,
    rxyz_matrix,
    skew,
)
from roboturb_ik.screws import (
    adjoint,
    joint_screw,
    pose_error_vector,
    screws_3p3r,
    transform_screws,
)


def fk_successive(T_c_r, screws_r, q, T_r_k):
    """Seed 001, eq. A.7: T_c_k = T_c_r prod_i D(s_i, s0_i, q_i) T_r_k, the screws (kind, s, s0,
    pitch) of joints c+1..k at the initial posture in the reference frame, D the production
    Rodrigues displacement (the network's joints compose it the same way)."""
    T = np.array(T_c_r, dtype=float)
    for (kind, s, s0, pitch), qi in zip(screws_r, q):
        if kind == 'P':
            T = T @ rodrigues(s, s0, 0.0, qi)
        else:
            T = T @ rodrigues(s, s0, qi, pitch * qi)
    return T @ T_r_k


def _dh_like(theta, L):
    """Independent reference: planar link = Rz(theta) then translation L along the new x."""
    T = np.eye(4)
    T[:3, :3] = rot_z(theta)
    S = np.eye(4)
    S[0, 3] = L
    return T @ S


def test_appendix_a_five_link_example_eq_a10():
    rng = np.random.default_rng(1)
    L = rng.uniform(0.1, 1.0, 5)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 5)
        # Reference frame at the middle of body 3 (Fig. A.5): joint table of §A.3.
        s0 = [-(L[0] + L[1] + L[2] / 2), -(L[1] + L[2] / 2), -L[2] / 2, L[2] / 2,
              L[2] / 2 + L[3]]
        screws = [('R', np.array([0, 0, 1.0]), np.array([x, 0, 0.0]), 0.0) for x in s0]
        T_c_r = np.eye(4)
        T_c_r[0, 3] = L[0] + L[1] + L[2] / 2                       # eq. A.8
        T_r_k = np.eye(4)
        T_r_k[0, 3] = L[2] / 2 + L[3] + L[4]                       # eq. A.9
        # Joint 1 sits at the base origin, so shift the screws: the table is relative to body 3.
        T = fk_successive(T_c_r, screws, q, T_r_k)
        c = np.cumsum(q)
        expected = np.eye(4)                                       # eq. A.10
        expected[:2, :2] = [[math.cos(c[4]), -math.sin(c[4])], [math.sin(c[4]), math.cos(c[4])]]
        expected[0, 3] = np.sum(L * np.cos(c))
        expected[1, 3] = np.sum(L * np.sin(c))
        # A.10 measures L1 from joint 1 at the base origin; the table puts joint 1 at x = 0 too.
        np.testing.assert_allclose(T, expected, atol=1e-12)


def test_fk_successive_equals_product_of_homogeneous_transforms_3d():
    rng = np.random.default_rng(2)
    for _ in range(50):
        n = 6
        q = rng.uniform(-np.pi, np.pi, n)
        # Independent chain: T = prod (Trans(o_i) Rot(axis_i, q_i)), axes in local frames.
        origins = rng.normal(size=(n, 3)) * 0.3
        axes = rng.normal(size=(n, 3))
        axes /= np.linalg.norm(axes, axis=1)[:, None]
        tool = np.eye(4)
        tool[:3, 3] = rng.normal(size=3)

        def chain(qv):
            T = np.eye(4)
            for o, a, qi in zip(origins, axes, qv):
                S = np.eye(4)
                S[:3, 3] = o
                R = np.eye(4)
                K = skew(a)
                R[:3, :3] = np.eye(3) + math.sin(qi) * K + (1 - math.cos(qi)) * K @ K
                T = T @ S @ R
            return T @ tool

        # Screws at the initial posture (q = 0) in the base frame.
        T0 = np.eye(4)
        screws = []
        for o, a in zip(origins, axes):
            S = np.eye(4)
            S[:3, 3] = o
            T0 = T0 @ S
            screws.append(('R', T0[:3, :3] @ a, T0[:3, 3].copy(), 0.0))
        T_home = chain(np.zeros(n))
        np.testing.assert_allclose(fk_successive(np.eye(4), screws, q, T_home), chain(q),
                                   atol=1e-12)


def test_rodrigues_batch_and_prismatic_helical():
    rng = np.random.default_rng(3)
    S = rng.normal(size=(8, 3))
    S /= np.linalg.norm(S, axis=1)[:, None]
    S0 = rng.normal(size=(8, 3))
    th, t = rng.normal(size=8), rng.normal(size=8)
    B = rodrigues_batch(S, S0, th, t)
    for i in range(8):
        np.testing.assert_allclose(B[i], rodrigues(S[i], S0[i], th[i], t[i]), atol=1e-14)
    # a batch of configurations (leading dimensions) is each configuration alone
    th2, t2 = rng.normal(size=(3, 2, 8)), rng.normal(size=(3, 2, 8))
    B2 = rodrigues_batch(S, S0, th2, t2)
    assert B2.shape == (3, 2, 8, 4, 4)
    np.testing.assert_array_equal(B2[2, 1], rodrigues_batch(S, S0, th2[2, 1], t2[2, 1]))
    # A point on the axis moves by t along it; the axis is invariant.
    T = rodrigues(S[0], S0[0], th[0], t[0])
    np.testing.assert_allclose(T[:3, :3] @ S0[0] + T[:3, 3], S0[0] + t[0] * S[0], atol=1e-14)


def test_screw_is_the_derivative_of_the_displacement():
    """xi qdot = (dT/dq T^-1)^vee, checked by central differences (eq. 4.2-4.3)."""
    rng = np.random.default_rng(4)
    s = rng.normal(size=3)
    s /= np.linalg.norm(s)
    s0 = rng.normal(size=3)
    for kind, h in (('R', 0.0), ('P', 0.0), ('H', 0.05)):
        q, e = 0.3, 1e-6

        def disp(x):
            return rodrigues(s, s0, 0.0 if kind == 'P' else x,
                             x if kind == 'P' else h * x)

        dT = (disp(q + e) - disp(q - e)) / (2 * e)
        X = dT @ np.linalg.inv(disp(q))
        twist = np.array([X[2, 1], X[0, 2], X[1, 0], X[0, 3], X[1, 3], X[2, 3]])
        np.testing.assert_allclose(twist, joint_screw(kind, s, s0, h), atol=1e-8)


def test_adjoint_transforms_screws_between_bodies_eq_4_6():
    rng = np.random.default_rng(5)
    T = np.eye(4)
    T[:3, :3] = rxyz_matrix(*rng.normal(size=3))
    T[:3, 3] = rng.normal(size=3)
    s = rng.normal(size=3)
    s /= np.linalg.norm(s)
    s0 = rng.normal(size=3)
    xi_b = joint_screw('R', s, s0)
    xi_a = joint_screw('R', T[:3, :3] @ s, T[:3, :3] @ s0 + T[:3, 3])
    np.testing.assert_allclose(adjoint(T) @ xi_b, xi_a, atol=1e-12)
    np.testing.assert_allclose(transform_screws(T, xi_b[:, None])[:, 0], xi_a, atol=1e-12)


def test_rxyz_round_trip_and_eq_6_15():
    rng = np.random.default_rng(6)
    for _ in range(100):
        a = rng.uniform(-1.4, 1.4, 3)
        R = rxyz_matrix(*a)
        np.testing.assert_allclose(rxyz_angles(R), a, atol=1e-12)
        # eq. 6.15 against an independent construction: scipy's intrinsic x-y-z rotation
        np.testing.assert_allclose(R, Rotation.from_euler('XYZ', a).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(R, rot_x(a[0]) @ rot_y(a[1]) @ rot_z(a[2]), atol=1e-14)


def test_3p3r_screws_are_the_derivative_of_its_displacement():
    rng = np.random.default_rng(7)
    qe = rng.normal(size=6) * 0.5

    def E(v):
        T = np.eye(4)
        T[:3, :3] = rxyz_matrix(*v[:3])
        T[:3, 3] = v[3:]
        return T

    np.testing.assert_allclose(pose_error_vector(E(qe)), qe, atol=1e-12)
    X = screws_3p3r(qe)
    for k in range(6):
        d = np.zeros(6)
        d[k] = 1e-6
        dT = (E(qe + d) - E(qe - d)) / 2e-6 @ np.linalg.inv(E(qe))
        tw = np.array([dT[2, 1], dT[0, 2], dT[1, 0], dT[0, 3], dT[1, 3], dT[2, 3]])
        np.testing.assert_allclose(tw, X[:, k], atol=1e-8)


def test_bad_axis_is_rejected():
    from roboturb_description.model import unit
    with pytest.raises(ValueError, match='axis must be a finite non-zero 3-vector'):
        unit([0, 0, 0])
