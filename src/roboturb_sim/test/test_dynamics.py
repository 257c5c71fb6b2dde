"""Lagrange-Euler vs Newton-Euler, the 2-link closed form and energy (seed 000, chapter 2)."""

import math

import numpy as np
import pytest
from numba import njit

from roboturb_sim.dynamics import (
    energy,
    inverse_dynamics,
    janus_model,
    lagrange_euler,
    mass_matrix,
    rk4_of,
    roboturb_dynamics,
    simulate_free,
)

RNG = np.random.default_rng(42)


@pytest.mark.parametrize('model', [janus_model(), roboturb_dynamics()], ids=['janus', 'roboturb'])
def test_lagrange_euler_equals_newton_euler(model):
    for _ in range(5):
        q, qd, qdd = (RNG.normal(size=model.n) for _ in range(3))
        D, h, c = lagrange_euler(model, q, qd)
        tau = inverse_dynamics(model, q, qd, qdd)
        assert np.abs(D @ qdd + h + c - tau).max() <= 1e-9 * np.abs(tau).max()
        np.testing.assert_allclose(mass_matrix(model, q), D, atol=1e-12)


def test_two_link_closed_form_of_section_2_2_5():
    m = janus_model()
    m1, m2, l1, l2, h1, h2, g = 3.0, 1.0, 0.3, 0.125, 0.07, 0.05, 9.81
    for _ in range(5):
        q, qd = RNG.normal(size=2), RNG.normal(size=2)
        D, h, c = lagrange_euler(m, q, qd)
        C1, C2, S2, C12 = math.cos(q[0]), math.cos(q[1]), math.sin(q[1]), math.cos(q.sum())
        d22 = m2 * l2 ** 2 / 3 + m2 * h2 ** 2 / 12
        D_cf = [[m1 * l1 ** 2 / 3 + m1 * h1 ** 2 / 12 + d22 + m2 * l1 ** 2 + m2 * l1 * l2 * C2,
                 d22 + m2 * l1 * l2 * C2 / 2], [d22 + m2 * l1 * l2 * C2 / 2, d22]]
        h_cf = [-m2 * l1 * l2 * S2 * qd[0] * qd[1] - m2 * l1 * l2 * S2 / 2 * qd[1] ** 2,
                m2 * l1 * l2 * S2 / 2 * qd[0] ** 2]
        c_cf = [m1 * g * l1 * C1 / 2 + m2 * g * l2 * C12 / 2 + m2 * g * l1 * C1,
                m2 * g * l2 * C12 / 2]
        np.testing.assert_allclose(D, D_cf, atol=1e-12)
        np.testing.assert_allclose(h, h_cf, atol=1e-12)
        np.testing.assert_allclose(c, c_cf, atol=1e-12)


def test_janus_double_pendulum_conserves_energy():
    """RK4 at the driver's 1 kHz: energy within 1e-6 of the largest kinetic energy over 50 s
    (at the seed's T = 0.01 s RK4 drifts by about 2 %: the driver integrates at 1 kHz)."""
    m = janus_model()
    t, Q, QD = simulate_free(m, [0.0, 0.0], [0.0, 0.0], 50.0, 0.001)
    idx = range(0, len(t), 250)
    E = np.array([energy(m, Q[k], QD[k]) for k in idx])
    KE = max(0.5 * QD[k] @ mass_matrix(m, Q[k]) @ QD[k] for k in idx)
    assert KE > 1.0                                   # it really swings
    assert np.abs(E - E[0]).max() <= 1e-6 * KE
    assert Q[:, 0].min() < -1.0                       # it falls through the bottom


def test_gravity_swing_energy_error_has_the_integrators_order():
    """The seed's gravity-only run (q = 0, u = 0) at its T = 0.01 s and at T/2: RK4's energy
    error falls by 2^4 = 16 (measured 15.9)."""
    m = janus_model()

    def drift(dt):
        t, Q, QD = simulate_free(m, [0.0, 0.0], [0.0, 0.0], 1.0, dt)
        E = np.array([energy(m, Q[k], QD[k]) for k in range(len(t))])
        return np.abs(E - E[0]).max()

    assert 13.0 < drift(0.01) / drift(0.005) < 19.0


@njit
def _cosine_forcing(ctx, t, q, qd):
    """q'' = w^2 cos(w t) (ctx = w): from rest, q = 1 - cos(w t), q' = w sin(w t)."""
    return np.full(q.shape, ctx * ctx * np.cos(ctx * t)), t


_rk4_of_cosine = rk4_of(_cosine_forcing)


@njit
def _rk4_cosine(w, t, q, qd, dt):
    """The step from Python (rk4_of's step has no CPython wrapper: compiled code calls it)."""
    return _rk4_of_cosine(w, t, q, qd, dt)


def test_rk4_passes_the_stage_times_and_reports_the_start():
    """The one RK4 on a time-dependent acceleration: the stage times reach ``accel`` (the
    solution is the analytic one to 4th order: halving dt divides the error by about 16) and
    what it measured is the step's start."""
    def error(dt, w=2.0):
        q, qd, t = np.zeros(2), np.zeros(2), 0.0
        for _ in range(int(round(1.0 / dt))):
            q, qd, start = _rk4_cosine(w, t, q, qd, dt)
            assert start == t
            t += dt
        return max(abs(q[0] - (1 - np.cos(w * t))), abs(qd[0] - w * np.sin(w * t)))

    assert error(0.1) < 1e-4
    assert 14.0 < error(0.1) / error(0.05) < 18.0
