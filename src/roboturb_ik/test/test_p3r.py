"""Davies Jacobian and extended Jacobian of the planar P3R (seed 001, eq. 4.14-4.21, 5.1-5.21)."""

import math

import numpy as np
import pytest

from roboturb_description.model import load_model
from roboturb_ik.chains import ppr, rpr
from roboturb_ik.closure import closure_norm, euler_step
from roboturb_ik.network import KinematicNetwork, Partition, extended_jacobian

MODEL = load_model('p3r')
L2, L3, L4 = (MODEL.data['lengths'][k] for k in ('L2', 'L3', 'L4'))
PA, QA = MODEL.joints[0].axis[:2]


def tool_pose(net, q):
    return net.pose(q, MODEL.tool_parent) @ MODEL.T_tool


def elbow_pose(net, q):
    return net.pose(q, MODEL.elbow_body) @ MODEL.T_elbow


def build(q_robot, obstacle=None):
    """P3R + PPR trajectory chain (+ RPR collision chain from ``obstacle`` to the elbow)."""
    tj, t_close = ppr('t_', 'base', MODEL.tool_parent)
    joints = MODEL.joints + tj
    robot_only = KinematicNetwork(MODEL.joints, MODEL.root, q_robot, lam=3)
    q = list(q_robot) + list(t_close(tool_pose(robot_only, q_robot)))
    cuts = ['t_rz']
    if obstacle is not None:
        T_o = np.eye(4)
        T_o[:2, 3] = obstacle
        cj, c_close = rpr('c_', 'base', MODEL.elbow_body, T_o)
        joints = joints + cj
        q += list(c_close(elbow_pose(robot_only, q_robot)))
        cuts.append('c_rz2')
    return KinematicNetwork(joints, MODEL.root, np.array(q), lam=3, cuts=cuts), np.array(q)


def eq_4_19(q):
    _, t2, t3, t4 = q
    s2, s23, s234 = math.sin(t2), math.sin(t2 + t3), math.sin(t2 + t3 + t4)
    c2, c23, c234 = math.cos(t2), math.cos(t2 + t3), math.cos(t2 + t3 + t4)
    return np.array([
        [0, 1, 1, 1],
        [PA, -L2 * s2 - L3 * s23 - L4 * s234, -L3 * s23 - L4 * s234, -L4 * s234],
        [QA, L2 * c2 + L3 * c23 + L4 * c234, L3 * c23 + L4 * c234, L4 * c234]])


def fd_jacobian(f, q, n, eps=1e-6):
    cols = []
    for k in range(n):
        d = np.zeros_like(q)
        d[k] = eps
        cols.append((f(q + d) - f(q - d)) / (2 * eps))
    return np.column_stack(cols)


def planar_pose(T):
    return np.array([math.atan2(T[1, 0], T[0, 0]), T[0, 3], T[1, 3]])


CONFIGS = np.random.default_rng(11).uniform([-0.3, -np.pi, -2.5, -2.5], [0.5, np.pi, 2.5, 2.5],
                                            (25, 4))


@pytest.mark.parametrize('qr', CONFIGS[:10])
def test_davies_jacobian_equals_finite_differences_and_eq_4_19(qr):
    net, q = build(qr)
    assert net.circuits == [['A', 'B', 'C', 'D', 't_px', 't_py', 't_rz']]
    np.testing.assert_array_equal(net.sigma[0], [1, 1, 1, 1, -1, -1, -1])       # eq. 4.14
    ev = net.evaluate(q)
    assert closure_norm(ev) < 1e-12
    J = Partition(net, ['t_rz', 't_px', 't_py'], square=False).jacobian(ev.N)   # eq. 4.18
    fd = fd_jacobian(lambda x: planar_pose(tool_pose(net, np.concatenate([x, q[4:]]))), qr, 4)
    np.testing.assert_allclose(J, fd, atol=1e-7)
    np.testing.assert_allclose(J, eq_4_19(qr), atol=1e-12)


def _ext(qr, obstacle):
    net, q = build(qr, obstacle)
    ev = net.evaluate(q)
    assert closure_norm(ev) < 1e-12
    cols = net.columns
    J = extended_jacobian(ev.N, cols(['t_rz', 't_px', 't_py', 'c_pr']), cols(['A', 'B', 'C', 'D']),
                          cols(['c_rz1', 'c_rz2']))
    return net, q, J


@pytest.mark.parametrize('qr', CONFIGS[10:])
def test_extended_jacobian_structure_eq_5_15_and_determinant_eq_5_17(qr):
    obstacle = np.random.default_rng(int(qr[0] * 1e6) % 2**31).uniform(-1, 1, 2)
    net, q, J = _ext(qr, obstacle)
    rz1 = q[net.index['c_rz1']]
    t2, t3 = qr[1], qr[2]
    np.testing.assert_allclose(J[:3], eq_4_19(qr), atol=1e-12)
    # Row 4 of eq. 5.15 (with L2 for the seed's L1 in column 2, a typo there).
    np.testing.assert_allclose(J[3], [PA * math.cos(rz1) + QA * math.sin(rz1),
                                      L2 * math.sin(rz1 - t2), 0, 0], atol=1e-12)
    # ... and independently: the rate of the distance obstacle-elbow, by finite differences.
    fd = fd_jacobian(lambda x: np.linalg.norm(
        elbow_pose(net, np.concatenate([x, q[4:]]))[:2, 3] - obstacle), qr, 4)
    np.testing.assert_allclose(J[3], fd[0], atol=1e-7)
    det = -L2 * L3 * (PA * math.cos(t2) + QA * math.sin(t2)) * math.sin(rz1 - t2 - t3)
    # J equals eq. 5.15 entry by entry (above), whose determinant is -(eq. 5.17): the seed's
    # printed sign is off; the magnitude and the singular set (eq. 5.18, 5.20) agree.
    assert np.linalg.det(J) == pytest.approx(-det, abs=1e-12)


def test_singular_configurations_eq_5_18_and_5_20():
    t2 = math.atan2(PA, -QA)                               # Pa c2 + Qa s2 = 0 (eq. 5.18)
    _, _, J = _ext(np.array([0.1, t2, 0.7, -0.4]), np.array([0.9, -0.6]))
    assert abs(np.linalg.det(J)) < 1e-12
    # rz1 = theta2 + theta3 (eq. 5.20): obstacle on the line of link 3 through the elbow.
    qr = np.array([0.1, 0.4, 0.9, -0.4])
    robot = KinematicNetwork(MODEL.joints, MODEL.root, qr, lam=3)
    C = elbow_pose(robot, qr)[:2, 3]
    a = qr[1] + qr[2]
    _, _, J = _ext(qr, C - 0.5 * np.array([math.cos(a), math.sin(a)]))
    assert abs(np.linalg.det(J)) < 1e-12
    # The dependency the seed names after eq. 5.21: row 4 = s3 row 1 + c23 row 2 + s23 row 3,
    # up to the sign of the row-2/3 terms in its planar screw convention.
    assert np.linalg.matrix_rank(J, tol=1e-9) == 3


def test_a_stack_of_configurations_is_each_configuration_alone():
    """A (2, 3, n) stack gives each configuration's tree poses, N, q_e, N_e (eq. 4.10, 6.15)
    and Euler update (eq. 6.16) with its own gain."""
    net, q = build(np.array([0.1, 0.4, -0.3, 0.2]), obstacle=(0.3, 0.5))
    part = Partition(net, net.joint_names[:4])
    Q = q + np.random.default_rng(2).normal(scale=0.3, size=(2, 3, q.size))
    ke_dt = np.linspace(0.5, 1.5, 6).reshape(2, 3)
    dq_p = np.full((2, 3, 4), 0.01)
    ev = net.evaluate(Q)
    step = euler_step(part, Q, dq_p, ev, ke_dt)
    assert ev.T_body.shape == (2, 3, len(net.bodies), 4, 4) and step.shape == Q.shape
    for idx in np.ndindex(2, 3):
        one = net.evaluate(Q[idx])
        for field in ('T_body', 'Xi', 'N', 'qe', 'Ne', 'T_cut'):
            np.testing.assert_allclose(getattr(ev, field)[idx], getattr(one, field),
                                       rtol=0, atol=1e-15, err_msg=field)
        np.testing.assert_allclose(step[idx], euler_step(part, Q[idx], dq_p[idx], one,
                                                         ke_dt[idx]), rtol=0, atol=1e-14)
        assert closure_norm(ev)[idx] == pytest.approx(closure_norm(one), abs=1e-15)
