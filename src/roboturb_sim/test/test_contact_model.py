"""The contact model (seed 002): the compliant surface's force and friction, the eight-gauge
wrist sensor and its calibration; the tool Jacobian against finite differences."""


import numpy as np
import pytest

from roboturb_sim.arm import roboturb_arm
from roboturb_sim.contact import (
    CompliantSurface,
    PlaneSurface,
    WristSensor,
    maltese_cross_calibration,
    wrench_at,
)
from roboturb_sim.operational import jacobian, tool_position

ARM = roboturb_arm()
RNG = np.random.default_rng(7)


def test_jacobian_matches_finite_differences_of_the_tool_point():
    q = ARM.q0 + 0.1
    J = jacobian(ARM.plant, q, ARM.p_last_tool)
    h = 1e-7
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        v = (tool_position(ARM.plant, q + dq, ARM.p_last_tool)
             - tool_position(ARM.plant, q - dq, ARM.p_last_tool)) / (2 * h)
        np.testing.assert_allclose(J[:3, j], v, atol=1e-7)


def test_contact_normal_force_never_pulls_and_friction_opposes_sliding():
    c = CompliantSurface(PlaneSurface([0, 0, 0], [0, 0, 1]), 1e4, 100.0, 0.3)
    f, d = c.force_on_tool([0, 0, -1e-3], [0, 0, 0])
    np.testing.assert_allclose(f, [0, 0, 10.0]) and d == pytest.approx(1e-3)
    f, _ = c.force_on_tool([0, 0, -1e-3], [0, 0, 1.0])          # leaving fast: no pull
    assert f[2] == 0.0
    f, _ = c.force_on_tool([0, 0, -1e-3], [0.1, 0, 0])
    assert f[0] == pytest.approx(-0.3 * 10.0, rel=1e-5) and f[2] == pytest.approx(10.0)
    assert np.all(c.force_on_tool([0, 0, 1e-3], [0.1, 0, -1])[0] == 0)   # not in contact


def test_wrist_sensor_recovers_the_wrench_and_its_noise_is_c_sigma_ct():
    w = np.array([3.0, -2.0, 5.0, 0.1, -0.2, 0.05])
    s = WristSensor(bias=np.linspace(-0.1, 0.1, 8))
    s.tare(1)
    np.testing.assert_allclose(s.measure(w), w, atol=1e-12)
    noisy = WristSensor(noise=1e-3, seed=3)
    X = np.array([noisy.measure(w) for _ in range(4000)])
    cov = noisy.C @ noisy.C.T * (1e-3 / noisy.gain) ** 2
    np.testing.assert_allclose(X.mean(axis=0), w, atol=4 * np.sqrt(np.diag(cov) / 4000).max())
    np.testing.assert_allclose(np.diag(np.cov(X.T)), np.diag(cov), rtol=0.1)


def test_calibration_matrix_has_the_maltese_cross_structure():
    C = maltese_cross_calibration(0.05)
    np.testing.assert_allclose(C[2], [0, 1] * 4)                 # F_z: the four z gauges
    np.testing.assert_allclose(C[5], [0.05, 0] * 4)              # M_z: the in-plane gauges
    assert np.linalg.matrix_rank(C) == 6


def test_wrench_about_a_centre():
    np.testing.assert_allclose(wrench_at([0, 0, -5.0], [0, 0, -0.3], np.zeros(3)),
                               [0, 0, -5, 0, 0, 0])
    np.testing.assert_allclose(wrench_at([1.0, 0, 0], [0, 0, -0.3], np.zeros(3)),
                               [1, 0, 0, 0, -0.3, 0])
