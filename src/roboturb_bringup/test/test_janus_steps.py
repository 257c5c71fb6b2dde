"""Seed 000, §5: the JANUS arm's steps through the joint driver at the seed's gains and
sample time (eq. 3.17 and eq. 3.20), by the study's ``step_response``."""

import math

import numpy as np
import pytest

from roboturb_bringup.studies.janus import KD, KP, settling_time, step_response
from roboturb_sim.driver import DriverSettings
from roboturb_sim.dynamics import janus_model, mass_matrix


def _seed_step(controller, ref_deg, rate, continuous, duration=60.0):
    """The seed's JANUS step at its gains: (times, reference, q (N, 2), qd (N, 2))."""
    qr = np.radians(ref_deg)
    t, q, qd, _ = step_response(
        janus_model(), qr, DriverSettings(kp=KP, kd=KD, path_tolerance=10, encoders=False,
                                          controller=controller, control_rate=rate,
                                          continuous=continuous), duration)
    return t[1:], qr, q[1:], qd[1:]


def test_eq_3_20_closes_the_loop_through_the_inertia():
    """Eq. 3.20 with an exact model: D(q) e'' + Kd e' + Kp e = 0 (the PD outside D), checked on
    the simulated motion by finite differences; eq. 3.17 gives e'' + Kd e' + Kp e = 0."""
    t, qr, q, qd = _seed_step('eq_3_20', (10, 10), 1000.0, True, 20.0)
    e, ed = qr - q, -qd
    edd = np.gradient(ed, t, axis=0)
    m = janus_model()
    for k in range(50, len(t) - 50, 97):
        D = mass_matrix(m, q[k])
        r = D @ edd[k] + KD * ed[k] + KP * e[k]
        assert np.abs(r).max() < 1e-6 * max(1.0, np.abs(KP * e[k]).max() * 1e3)


@pytest.mark.parametrize('ref', [(10, 10), (90, 0)])
def test_seed_gains_eq_3_20_has_no_overshoot_and_settles_slower_than_eq_3_17(ref):
    """At the seed's gains and sample time (T = 0.01 s), eq. 3.20 (the law the seed used)
    settles (2 %) in 20-25 s without overshoot (the seed: ts = 25 s); eq. 3.17 with the same
    gains is the designed second-order response: 1.5 % overshoot, 15 s (continuous control)."""
    t, qr, q, _ = _seed_step('eq_3_20', ref, 100.0, False)
    moving = np.flatnonzero(qr != 0)
    e = (qr - q)[:, moving] / qr[moving]
    assert e.min() > -1e-3                                     # no overshoot
    ts = [settling_time(t, e[:, j]) for j in range(e.shape[1])]
    assert all(20.0 <= s <= 25.5 for s in ts), ts
    t, qr, q, _ = _seed_step('eq_3_17', ref, 1000.0, True)
    e = (qr - q)[:, moving] / qr[moving]
    overshoot = -e.min()
    assert overshoot == pytest.approx(math.exp(-math.pi * 0.8 / math.sqrt(1 - 0.64)), rel=0.05)
    assert all(abs(settling_time(t, e[:, j]) - 14.95) < 0.2 for j in range(e.shape[1]))


def test_at_the_seeds_sample_time_only_eq_3_20_gives_the_seeds_response():
    """Seed 000, §5: T = 0.01 s (control held for T), Kp = 0.063165, Kd = 0.402124. Eq. 3.20
    settles in 25 s +- 2 s without overshoot at (10°, 10°); eq. 3.17 does not: the held gravity
    term's negative damping is as large as its D-scaled damping on the light joint 2 (with
    g = 0 the same law gives the designed 1.5 %)."""
    t, qr, q, _ = _seed_step('eq_3_20', (10, 10), 100.0, False)
    e = (qr - q) / qr
    assert e.min() > -1e-3
    assert abs(max(settling_time(t, e[:, j]) for j in range(2)) - 25.0) <= 2.0
    t, qr, q, _ = _seed_step('eq_3_17', (10, 10), 100.0, False)
    e = (qr - q) / qr
    assert -e.min() > 0.1
    qr = np.radians([10.0, 10.0])
    t, q, _, _ = step_response(janus_model(0.0), qr, DriverSettings(
        controller='eq_3_17', kp=KP, kd=KD, control_rate=100.0, encoders=False,
        path_tolerance=10), 40.0)
    e = (qr - q) / qr
    assert -e.min() == pytest.approx(math.exp(-math.pi * 0.8 / 0.6), rel=0.02)
