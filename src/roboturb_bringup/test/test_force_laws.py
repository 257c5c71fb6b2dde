"""Force control (seed 002): the laws against their closed-loop equations (the contact model and
the wrist sensor: roboturb_sim/test/test_contact_model.py)."""

import math

import numpy as np
import pytest

from roboturb_bringup.studies.contact_1dof import simulate_1dof
from roboturb_bringup.studies.force_laws import (
    HybridFeedback,
    Impedance1,
    SingularTask,
    constrained_dynamics,
    dynamic_hybrid_torque,
    dynamic_hybrid_torque_simplified,
    impedance_torque,
    impedance_torque_low_speed,
    impedance_torque_natural_inertia,
    law_3a,
    law_3b,
    law_4,
    plant_acceleration,
    stiffness_torque,
)
from roboturb_sim.arm import roboturb_arm
from roboturb_sim.dynamics import forward_dynamics, janus_model, mass_and_bias, roboturb_dynamics
from roboturb_sim.operational import jacobian, jacobian_dot_qdot, tool_position

ARM = roboturb_arm()
ROBOT, Q0, TOOL = ARM.plant, ARM.q0, ARM.p_last_tool
RNG = np.random.default_rng(7)


def _target_acc(t: Impedance1, x, xd, F, x_ref, xd_ref):
    return (F - t.d * (xd - xd_ref) - t.k * (x - x_ref)) / t.m        # eq. 2


@pytest.mark.parametrize('trial', range(20))
def test_1dof_laws_give_the_target_impedance_for_any_plant(trial):
    plant = Impedance1(*RNG.uniform([0.1, 0.0, 0.0], [10.0, 50.0, 1e4]))
    target = Impedance1.from_zeta(RNG.uniform(0.1, 10.0), RNG.uniform(1.0, 1e4),
                                  RNG.uniform(0.7, 1.0))
    x, xd, F, x_ref, xd_ref = RNG.normal(size=5)
    want = _target_acc(target, x, xd, F, x_ref, xd_ref)
    f3a = law_3a(plant, target, x, xd, want, x_ref, xd_ref)            # x'' measured
    assert plant_acceleration(plant, x, xd, f3a, F) == pytest.approx(want, rel=1e-10, abs=1e-9)
    f3b = law_3b(plant, target, x, xd, F, x_ref, xd_ref)               # F measured
    assert plant_acceleration(plant, x, xd, f3b, F) == pytest.approx(want, rel=1e-10, abs=1e-9)
    same_mass = Impedance1(plant.m, target.d, target.k)                 # eq. 4: m_d = m_a
    f4 = law_4(plant, same_mass, x, xd, x_ref, xd_ref)
    assert plant_acceleration(plant, x, xd, f4, F) == pytest.approx(
        _target_acc(same_mass, x, xd, F, x_ref, xd_ref), rel=1e-10, abs=1e-9)


def test_1dof_steady_state_is_x_ref_plus_f_over_k():
    plant, target = Impedance1(2.0, 1.0, 50.0), Impedance1.from_zeta(1.0, 400.0, 0.9)
    _, x = simulate_1dof(plant, target, '3b', F=8.0, x_ref=0.01, duration=3.0)
    assert x[-1] == pytest.approx(0.01 + 8.0 / 400.0, rel=1e-6)


def test_1dof_step_overshoot_at_zeta_0_7_is_4_6_percent():
    plant = Impedance1(2.0, 3.0, 100.0)
    target = Impedance1.from_zeta(plant.m, 800.0, 0.7)
    _, x = simulate_1dof(plant, target, '4', F=0.0, x_ref=1.0, duration=2.0)
    overshoot = x.max() - 1.0
    assert overshoot == pytest.approx(math.exp(-math.pi * 0.7 / math.sqrt(1 - 0.49)), rel=1e-3)
    assert overshoot == pytest.approx(0.046, abs=5e-4)


def _arm_terms(q, qd, model=ROBOT):
    a = model.arrays()
    H, cN = mass_and_bias(a, q, qd)
    J = jacobian(model, q, TOOL)
    return a, H, cN, J, jacobian_dot_qdot(model, q, qd, TOOL)


@pytest.mark.parametrize('trial', range(5))
def test_operational_impedance_eq_18_closes_on_eq_7(trial):
    q = Q0 + RNG.normal(0, 0.2, 7)
    qd = RNG.normal(0, 0.3, 7)
    a, H, cN, J, Jdqd = _arm_terms(q, qd)
    M_d, D_d, K_d = (np.diag(RNG.uniform(1, 5, 6)), np.diag(RNG.uniform(10, 50, 6)),
                     np.diag(RNG.uniform(100, 1e3, 6)))
    F, y_e, yd_e, ydd_d = (RNG.normal(size=6) for _ in range(4))
    for null in (None, RNG.normal(size=7)):
        tau = impedance_torque(H, cN, J, Jdqd, F, y_e, yd_e, ydd_d, (M_d, D_d, K_d), null)
        qdd = forward_dynamics(a, q, qd, tau + J.T @ F)             # eq. 14
        ydd = J @ qdd + Jdqd
        residual = M_d @ (ydd - ydd_d) + D_d @ yd_e + K_d @ y_e - F
        assert np.abs(residual).max() < 1e-9 * max(1.0, np.abs(K_d @ y_e).max())


def _eq_19_residual(H, J, ydd, yd_e, y_e, F, gains):
    """M_y y'' + D_d y_e' + K_d y_e - K_Fd F (eq. 19) with the arm's own task inertia
    M_y = (J H^-1 J^T)^-1 (for the redundant arm: the operational-space inertia)."""
    D_d, K_d, K_Fd = gains
    M_y = np.linalg.inv(J @ np.linalg.solve(H, J.T))
    return M_y @ ydd + D_d @ yd_e + K_d @ y_e - K_Fd @ F


def _eq_19_gains():
    return (np.diag(RNG.uniform(10, 50, 6)), np.diag(RNG.uniform(100, 1e3, 6)),
            np.diag(RNG.uniform(0.2, 3.0, 6)))


@pytest.mark.parametrize('trial', range(5))
def test_natural_inertia_impedance_eq_20_closes_on_eq_19(trial):
    """Eq. 20 on the Roboturb's dynamics (eq. 14: H qdd + c_N = tau + J^T F) gives the
    target of eq. 19, M_y(q) y'' + D_d y_e' + K_d y_e = K_Fd F, at any posture and speed."""
    q, qd = Q0 + RNG.normal(0, 0.2, 7), RNG.normal(0, 0.3, 7)
    a, H, cN, J, Jdqd = _arm_terms(q, qd)
    D_d, K_d, K_Fd = gains = _eq_19_gains()
    F, y_e, yd_e = (RNG.normal(size=6) for _ in range(3))
    tau = impedance_torque_natural_inertia(cN, H, J, Jdqd, F, y_e, yd_e, D_d, K_d, K_Fd)
    ydd = J @ forward_dynamics(a, q, qd, tau + J.T @ F) + Jdqd
    residual = _eq_19_residual(H, J, ydd, yd_e, y_e, F, gains)
    assert np.abs(residual).max() < 1e-9 * max(1.0, np.abs(K_d @ y_e).max())


def test_low_speed_impedance_eq_22_is_eq_20_at_rest_and_errs_by_the_square_of_the_speed():
    """Eq. 22 (eq. 21 with gravity) drops eq. 20's velocity terms: at rest it is eq. 20
    (c_N = g, J' qd = 0) and closes on eq. 19; moving, its error on eq. 19 is the centrifugal
    and Coriolis terms and J' qd, quadratic in qd: twice the speed, four times the error."""
    q, direction = Q0 + RNG.normal(0, 0.2, 7), RNG.normal(0, 0.3, 7)
    D_d, K_d, K_Fd = gains = _eq_19_gains()
    F, y_e, yd_e = (RNG.normal(size=6) for _ in range(3))
    a, H, g, J, _ = _arm_terms(q, np.zeros(7))
    tau = impedance_torque_low_speed(g, J, F, y_e, yd_e, D_d, K_d, K_Fd)
    np.testing.assert_allclose(tau, impedance_torque_natural_inertia(
        g, H, J, np.zeros(6), F, y_e, yd_e, D_d, K_d, K_Fd), rtol=1e-12, atol=1e-9)
    errors = []
    for speed in (0.0, 0.5, 1.0):
        qd = speed * direction
        ydd = J @ forward_dynamics(a, q, qd, tau + J.T @ F) + jacobian_dot_qdot(ROBOT, q, qd,
                                                                                TOOL)
        errors.append(np.linalg.norm(_eq_19_residual(H, J, ydd, yd_e, y_e, F, gains)))
    assert errors[0] < 1e-9 * np.abs(K_d @ y_e).max()
    assert errors[1] > 1e-6 and errors[2] / errors[1] == pytest.approx(4.0, rel=1e-6)


def test_stiffness_control_eq_23_gives_k_d_as_the_static_stiffness():
    """At rest under an external force F, tau = g - J^T K_d J q_e balances J^T F: the tool
    moves by dy with F / dy = K_d (to first order in dy)."""
    K_d = np.diag([2e4, 1e4, 5e3, 200.0, 200.0, 200.0])
    a = ROBOT.arrays()
    q_d = Q0.copy()
    y0 = tool_position(ROBOT, q_d, TOOL)
    for axis in range(3):
        F = np.zeros(6)
        F[axis] = 2.0
        q = q_d.copy()
        for _ in range(30):                      # static equilibrium by Newton (min-norm)
            def r(qq):
                J = jacobian(ROBOT, qq, TOOL)
                g = mass_and_bias(a, qq, np.zeros(7))[1]
                return stiffness_torque(g, J, K_d, qq - q_d) + J.T @ F - g
            R0 = r(q)
            Jn = np.column_stack([(r(q + 1e-7 * e) - R0) / 1e-7 for e in np.eye(7)])
            q = q - np.linalg.lstsq(Jn, R0, rcond=1e-10)[0]
        dy = tool_position(ROBOT, q, TOOL) - y0
        assert F[axis] / dy[axis] == pytest.approx(K_d[axis, axis], rel=2e-3)
        others = np.delete(dy, axis)
        assert np.abs(others).max() < 1e-3 * abs(dy[axis]) + 1e-9


def _flat_frame():
    """E (6, 6): E_p = tangents x, y and the three rotations; E_f = the normal z (m = 1)."""
    E = np.zeros((6, 6))
    E[0, 0], E[1, 1] = 1.0, 1.0
    E[2, 3], E[3, 4], E[4, 5] = 1.0, 1.0, 1.0
    E[5, 2] = 1.0
    return E


@pytest.mark.parametrize('trial', range(5))
def test_dynamic_hybrid_gives_u1_and_u2_and_the_null_space_leaves_the_task(trial):
    q = Q0 + RNG.normal(0, 0.2, 7)
    qd = RNG.normal(0, 0.3, 7)
    qd -= np.linalg.pinv(jacobian(ROBOT, q, TOOL)[[2]]) @ (jacobian(ROBOT, q, TOOL)[[2]] @ qd)
    _, H, cN, J, Jdqd = _arm_terms(q, qd)
    E = _flat_frame()
    u1, u2 = RNG.normal(size=5), RNG.uniform(1, 20, 1)
    qdds = []
    for k in (None, RNG.normal(size=7)):
        tau = dynamic_hybrid_torque(H, cN, J, Jdqd, E, np.zeros(6), 1, u1, u2, k)
        qdd, f_F = constrained_dynamics(H, cN, J, Jdqd, E[5:], np.zeros(1), tau)
        np.testing.assert_allclose(f_F, u2, atol=1e-9 * max(1, abs(u2[0])))       # eq. 60b
        ydd_p = E[:5] @ (J @ qdd + Jdqd)
        np.testing.assert_allclose(ydd_p, u1, atol=1e-9)                          # eq. 60a
        assert abs(E[5] @ (J @ qdd + Jdqd)) < 1e-9                  # stays on the surface
        qdds.append(qdd)
    assert np.abs(qdds[0] - qdds[1]).max() > 1e-3                   # k moved the null space


def test_simplified_hybrid_eq_62_is_the_full_law_at_rest_without_gravity():
    m0 = roboturb_dynamics()
    m0.gravity = np.zeros(3)
    q = Q0 + 0.05
    _, H, cN, J, Jdqd = _arm_terms(q, np.zeros(7), m0)
    E = _flat_frame()
    u1, u2 = RNG.normal(size=5), np.array([5.0])
    full = dynamic_hybrid_torque(H, cN, J, Jdqd, E, np.zeros(6), 1, u1, u2)
    np.testing.assert_allclose(dynamic_hybrid_torque_simplified(H, J, E, 1, u1, u2), full,
                               atol=1e-10)


def test_singular_task_is_reported_not_divided_by():
    q = Q0.copy()
    q[3] = 0.0
    q[2] = 0.0                                  # elbow stretched across the rail (App. B)
    _, H, cN, J, Jdqd = _arm_terms(q, np.zeros(7))
    with pytest.raises(SingularTask, match='rank 5 < 6'):
        dynamic_hybrid_torque(H, cN, J, Jdqd, _flat_frame(), np.zeros(6), 1, np.zeros(5),
                              np.ones(1))


def test_hybrid_position_loop_has_no_effect_along_the_force_direction():
    m = janus_model()
    q = np.array([-0.5, -1.0])
    tool = np.array([0.125, 0, 0])
    J = jacobian(m, q, tool)[:2]
    p = tool_position(m, q, tool)[:2]
    ctrl = HybridFeedback(np.eye(2), np.diag([1.0, 0.0]), np.eye(2) * 400, np.eye(2) * 40,
                          np.eye(2) * 8)
    a = ctrl.torque(J, p, np.zeros(2), p + [0.01, 0.0], np.zeros(2), np.zeros(2),
                    np.array([0, -5.0]), 0.0)
    ctrl.integral[:] = 0
    b = ctrl.torque(J, p, np.zeros(2), p + [0.01, 0.3], np.zeros(2), np.zeros(2),
                    np.array([0, -5.0]), 0.0)
    np.testing.assert_allclose(a, b, atol=1e-12)
