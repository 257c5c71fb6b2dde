"""CRBA and the articulated-body algorithm against the Lagrange-Euler and Newton-Euler
references (RBDA ch. 6-7; seed 000, eq. 2.23-2.29)."""

import numpy as np
import pytest

from roboturb_sim.articulated import aba, crba
from roboturb_sim.dynamics import (
    forward_dynamics,
    janus_model,
    lagrange_euler,
    mass_and_bias,
    roboturb_dynamics,
)

RNG = np.random.default_rng(11)
MODELS = {'roboturb': roboturb_dynamics(), 'janus': janus_model()}


@pytest.mark.parametrize('name', MODELS)
def test_crba_equals_the_newton_euler_and_lagrange_euler_mass_matrix(name):
    m = MODELS[name]
    a = m.arrays()
    for _ in range(10):
        q = RNG.uniform(-1.5, 1.5, m.n)
        H = crba(a, q)
        D_ne = mass_and_bias(a, q, np.zeros(m.n))[0]
        np.testing.assert_allclose(H, D_ne, atol=1e-12)
        np.testing.assert_allclose(H, H.T, atol=0)
    q = RNG.uniform(-1.5, 1.5, m.n)
    D_le = lagrange_euler(m, q, np.zeros(m.n))[0]
    np.testing.assert_allclose(crba(a, q), D_le, atol=1e-12)


@pytest.mark.parametrize('name', MODELS)
def test_aba_equals_the_mass_matrix_solve(name):
    m = MODELS[name]
    a = m.arrays()
    for _ in range(10):
        q, qd = RNG.uniform(-1.5, 1.5, m.n), RNG.normal(0, 1.0, m.n)
        tau = RNG.normal(0, 20.0, m.n)
        ref = forward_dynamics(a, q, qd, tau)
        np.testing.assert_allclose(aba(a, q, qd, tau), ref, rtol=1e-10, atol=1e-10)


def test_aba_free_fall_along_the_rail():
    """Gravity along the rail and no torque anywhere: the arm falls as one rigid body (in the
    falling frame there is no gravity, so nothing rotates): q1'' = -g, the others 0."""
    m = roboturb_dynamics()
    m.gravity = np.array([0.0, -9.81, 0.0])
    a = m.arrays()
    q = RNG.uniform(-1.0, 1.0, m.n)
    qdd = aba(a, q, np.zeros(m.n), np.zeros(m.n))
    assert qdd[0] == pytest.approx(-9.81, rel=1e-12)
    np.testing.assert_allclose(qdd[1:], 0.0, atol=1e-12)
