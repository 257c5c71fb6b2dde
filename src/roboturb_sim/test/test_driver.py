"""Linearizing control (seed 000, eq. 3.16-3.20) and the driver's safety (issue 5)."""

import math

import numpy as np
import pytest

from roboturb_description.model import encoder_counts, initial_configuration
from roboturb_description.model import roboturb_model as kinematics
from roboturb_sim.driver import (
    EXECUTING,
    FAULT,
    HOLDING,
    IDLE,
    DriverSettings,
    JointDriver,
    Limits,
    TrajectoryRejected,
    hold_plan,
    step_response,
)
from roboturb_sim.dynamics import inverse_dynamics, janus_model, mass_matrix, roboturb_model

KP, KD = 0.063165, 0.402124          # the seed's gains (ts = 25 s, xi = 0.8)


def _janus_step(ref_deg, settings, model=None, duration=50.0):
    m = janus_model()
    L = Limits(np.full(2, -10.0), np.full(2, 10.0), np.full(2, 10.0), np.full(2, 1e3))
    d = JointDriver(m, L, settings=settings)
    if model is not None:
        d._ctrl = model.arrays()
    qr = np.radians(ref_deg)
    d.plan = hold_plan(qr, 0.0, duration + 1.0)      # the reference stays on (no brakes)
    d.state = EXECUTING
    w = math.sqrt(KP)
    z = KD / (2 * w)
    wd = w * math.sqrt(1 - z * z)
    dev, e25 = 0.0, None
    for _ in range(int(duration / 0.01)):
        d.advance(0.01)
        t = d.t
        ea = qr * math.exp(-z * w * t) * (math.cos(wd * t) + z / math.sqrt(1 - z * z)
                                          * math.sin(wd * t))
        dev = max(dev, float(np.abs(qr - d.q - ea).max()))
        if e25 is None and t >= 25.0 - 1e-9:
            e25 = np.abs(qr - d.q) / np.abs(qr).max()
    return dev, e25


@pytest.mark.parametrize('ref', [(10, 10), (90, 0)])
def test_exact_model_gives_the_designed_error_dynamics(ref):
    s = DriverSettings(kp=KP, kd=KD, path_tolerance=10, encoders=False, continuous=True)
    dev, e25 = _janus_step(ref, s)
    assert dev < 1e-6                       # e'' + Kd e' + Kp e = 0, analytic
    assert e25.max() < 0.02                 # settled (2 %) by ts = 25 s, as the seed reports


@pytest.mark.parametrize('eps', [0.2, -0.2])
def test_mass_error_gives_the_analytic_steady_state_error(eps):
    """Controller masses (1 + eps) x the plant's: at rest, c(q) = (1 + eps)(D(q) Kp e + c(q)),
    so e = -eps / ((1 + eps) Kp) D(q)^-1 c(q) at q = qr - e (solved by fixed point)."""
    kp, kd = 400.0, 40.0
    m = janus_model()
    qr = np.radians([60.0, -30.0])
    e = np.zeros(2)
    for _ in range(50):
        q = qr - e
        c = inverse_dynamics(m, q, np.zeros(2), np.zeros(2))
        e = -eps / ((1 + eps) * kp) * np.linalg.solve(mass_matrix(m, q), c)
    q = _janus_hold(qr, DriverSettings(kp=kp, kd=kd, path_tolerance=100, encoders=False,
                                       continuous=True, controller_mass_error=eps), 3.0)
    assert np.abs(e).max() > 1e-3                    # the error is there and measurable
    np.testing.assert_allclose(qr - q, e, atol=1e-7)


def test_pd_with_exact_gravity_compensation_settles_on_the_reference():
    qr = np.radians([60.0, -30.0])
    q = _janus_hold(qr, DriverSettings(controller='pd', kp=400.0, kd=40.0, path_tolerance=100,
                                       encoders=False, continuous=True), 5.0)
    np.testing.assert_allclose(q, qr, atol=1e-7)


def _janus_hold(qr, settings, duration):
    m = janus_model()
    L = Limits(np.full(2, -10.0), np.full(2, 10.0), np.full(2, 100.0), np.full(2, 1e4))
    d = JointDriver(m, L, settings=settings, q0=qr + np.radians([5.0, -5.0]))
    d.plan = hold_plan(qr, 0.0, duration + 1.0)
    d.state = EXECUTING
    d.advance(duration)
    return d.q.copy()


KIN = kinematics()
LIM = Limits(*(np.array([getattr(KIN.limits[j.name], a) for j in KIN.joints])
               for a in ('lower', 'upper', 'velocity', 'effort')))
COUNTS = encoder_counts(KIN)
Q0 = np.array(initial_configuration(KIN))


def _roboturb_driver(**kw):
    limits = Limits(LIM.lower.copy(), LIM.upper.copy(), LIM.velocity.copy(), LIM.effort.copy())
    return JointDriver(roboturb_model(), limits, COUNTS, DriverSettings(**kw), Q0)


def _smooth(duration=4.0, n=81, amp=0.15):
    t = np.linspace(0.5, duration, n)
    s = (t - t[0]) / (t[-1] - t[0])
    blend = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5          # zero velocity at both ends
    dblend = (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / (t[-1] - t[0])
    dd = (60 * s - 180 * s ** 2 + 120 * s ** 3) / (t[-1] - t[0]) ** 2
    offs = amp * np.array([0.5, 0.3, -1, 1, 0.8, -0.6, 1])
    return t, Q0 + blend[:, None] * offs, dblend[:, None] * offs, dd[:, None] * offs


def test_roboturb_tracks_a_smooth_trajectory_with_encoders():
    d = _roboturb_driver()
    t, q, qd, qdd = _smooth()
    d.accept(KIN.joint_names, t, q, qd, qdd)
    for _ in range(500):
        d.advance(0.01)
    assert d.state == IDLE, d.last_error
    # stated bound: 2e-4 (m or rad) with quantized encoders and the digital (ZOH) controller
    assert d.max_err.max() < 2e-4
    assert np.abs(d.q - q[-1]).max() < 1e-4


@pytest.mark.parametrize('mutate,match', [
    (lambda a: a.update(names=list(reversed(KIN.joint_names))), 'joint names'),
    (lambda a: a.update(t=a['t'][:0], q=a['q'][:0], qd=None, qdd=None), 'no points'),
    (lambda a: a['t'].__setitem__(5, a['t'][4]), 'not strictly increasing at point 5'),
    (lambda a: a['qd'].__setitem__(-1, 0.1), 'non-zero velocity'),
    (lambda a: a['q'].__setitem__((3, 0), np.nan), 'non-finite'),
    (lambda a: a['q'].__setitem__((10, 3), 9.0), 'joint_4 leaves its position limits'),
    (lambda a: a.update(start=-100.0), 'ended'),
])
def test_invalid_trajectories_are_rejected_and_the_motion_continues(mutate, match):
    ref = _roboturb_driver()
    d = _roboturb_driver()
    t, q, qd, qdd = _smooth()
    for drv in (ref, d):
        drv.accept(KIN.joint_names, t, q, qd, qdd)
        drv.advance(1.0)
    t2, q2, qd2, qdd2 = _smooth(amp=-0.1)
    args = dict(names=list(KIN.joint_names), t=t2.copy(), q=q2.copy(), qd=qd2.copy(),
                qdd=qdd2.copy(), start=None)
    mutate(args)
    with pytest.raises(TrajectoryRejected, match=match):
        d.accept(args['names'], args['t'], args['q'], args['qd'], args['qdd'], args['start'])
    ref.advance(1.0)
    d.advance(1.0)
    assert d.state == EXECUTING
    np.testing.assert_array_equal(d.q, ref.q)


def test_a_limit_crossing_holds_the_arm_and_faults():
    d = _roboturb_driver()
    d.limits.upper[0] = Q0[0] + 0.02            # the rail may move only 2 cm
    t, q, qd, qdd = _smooth()
    d.limits.upper[0] = 10.0
    d.accept(KIN.joint_names, t, q, qd, qdd)
    d.limits.upper[0] = Q0[0] + 0.02
    for _ in range(400):
        d.advance(0.01)
    assert d.state == FAULT and 'position limit' in d.last_error
    held = d.q.copy()
    for _ in range(100):
        d.advance(0.01)
    assert np.abs(d.q - held).max() < 5e-3 and np.abs(d.qd).max() < 1e-2


def test_stop_holds_and_start_resumes():
    d = _roboturb_driver()
    t, q, qd, qdd = _smooth()
    d.accept(KIN.joint_names, t, q, qd, qdd)
    d.advance(1.5)
    d.stop()
    assert d.state == HOLDING
    d.advance(1.0)
    at_stop = d.q.copy()
    d.advance(1.0)
    assert np.abs(d.q - at_stop).max() < 1e-3
    d.start()
    assert d.state == EXECUTING
    for _ in range(600):
        d.advance(0.01)
    assert d.state == IDLE and np.abs(d.q - q[-1]).max() < 1e-4


def _seed_step(controller, ref_deg, rate, continuous, duration=60.0):
    """The seed's JANUS step at its gains: (times, reference, q (N, 2), qd (N, 2))."""
    qr = np.radians(ref_deg)
    t, q, qd, _ = step_response(
        janus_model(), qr, DriverSettings(kp=KP, kd=KD, path_tolerance=10, encoders=False,
                                          controller=controller, control_rate=rate,
                                          continuous=continuous), duration)
    return t[1:], qr, q[1:], qd[1:]


def _settling(t, e, band=0.02):
    outside = np.flatnonzero(np.abs(e) > band)
    return t[min(outside[-1] + 1, len(t) - 1)] if outside.size else 0.0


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
    ts = [_settling(t, e[:, j]) for j in range(e.shape[1])]
    assert all(20.0 <= s <= 25.5 for s in ts), ts
    t, qr, q, _ = _seed_step('eq_3_17', ref, 1000.0, True)
    e = (qr - q)[:, moving] / qr[moving]
    overshoot = -e.min()
    assert overshoot == pytest.approx(math.exp(-math.pi * 0.8 / math.sqrt(1 - 0.64)), rel=0.05)
    assert all(abs(_settling(t, e[:, j]) - 14.95) < 0.2 for j in range(e.shape[1]))


def test_at_the_seeds_sample_time_only_eq_3_20_gives_the_seeds_response():
    """Seed 000, §5: T = 0.01 s (control held for T), Kp = 0.063165, Kd = 0.402124. Eq. 3.20
    settles in 25 s +- 2 s without overshoot at (10°, 10°); eq. 3.17 does not: the held gravity
    term's negative damping is as large as its D-scaled damping on the light joint 2 (with
    g = 0 the same law gives the designed 1.5 %)."""
    t, qr, q, _ = _seed_step('eq_3_20', (10, 10), 100.0, False)
    e = (qr - q) / qr
    assert e.min() > -1e-3
    assert abs(max(_settling(t, e[:, j]) for j in range(2)) - 25.0) <= 2.0
    t, qr, q, _ = _seed_step('eq_3_17', (10, 10), 100.0, False)
    e = (qr - q) / qr
    assert -e.min() > 0.1
    qr = np.radians([10.0, 10.0])
    t, q, _, _ = step_response(janus_model(0.0), qr, DriverSettings(
        controller='eq_3_17', kp=KP, kd=KD, control_rate=100.0, encoders=False,
        path_tolerance=10), 40.0)
    e = (qr - q) / qr
    assert -e.min() == pytest.approx(math.exp(-math.pi * 0.8 / 0.6), rel=0.02)
