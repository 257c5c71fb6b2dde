"""Linearizing control (seed 000, eq. 3.16-3.20) and the driver's safety (issue 5)."""

import math

import numpy as np
import pytest

from roboturb_sim.arm import roboturb_arm
from roboturb_sim.driver import (
    EXECUTING,
    FAULT,
    HOLDING,
    IDLE,
    DriverSettings,
    JointDriver,
    Limits,
    TrajectoryRejected,
)
from roboturb_sim.dynamics import inverse_dynamics, janus_model, mass_matrix

KP, KD = 0.063165, 0.402124          # the seed's gains (ts = 25 s, xi = 0.8)


def _janus_step(ref_deg, settings, model=None, duration=50.0):
    m = janus_model()
    L = Limits(np.full(2, -10.0), np.full(2, 10.0), np.full(2, 10.0), np.full(2, 1e3))
    d = JointDriver(m, L, settings=settings)
    if model is not None:
        d._ctrl = model.arrays()
    qr = np.radians(ref_deg)
    d.regulate(qr, duration + 1.0)      # the reference stays on (no brakes)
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
    d.regulate(qr, duration + 1.0)
    d.advance(duration)
    return d.q.copy()


ARM = roboturb_arm()
KIN, Q0 = ARM.kin, ARM.q0


def _roboturb_driver(**kw):
    return ARM.driver(DriverSettings(**kw))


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


def test_a_stamp_already_past_starts_partway_and_says_so():
    """joint_trajectory_controller's semantics: the points at or before the driver's clock are
    passed, the motion joins the next one; the note counts them and the driver keeps the
    origin and the lateness. A zero stamp ("now") is never late."""
    t, q, qd, qdd = _smooth()                       # points from 0.5 s on, every 0.04375 s
    now = _roboturb_driver()
    assert now.accept(KIN.joint_names, t, q, qd, qdd) == ''
    assert now.motion_origin == now.t and now.motion_late == 0.0
    late = _roboturb_driver()
    late.advance(0.2)
    origin = late.t - 0.6                           # the stamp gave 0.6 s ago
    note = late.accept(KIN.joint_names, t, q, qd, qdd, start=origin)
    passed = int(np.sum(origin + t <= late.t))      # 0.5, 0.54375, 0.5875
    assert passed == 3
    assert f'its first {passed} points passed' in note and 'started 0.600 s' in note
    assert late.motion_origin == origin and late.motion_late == pytest.approx(0.6)
    # past point 3 (at origin + t[3]) both follow the same segments, at their own origins
    late.advance(1.0)
    now.advance(late.t - origin)
    assert late.state == now.state == EXECUTING
    np.testing.assert_allclose(late.reference()[0], now.reference()[0], rtol=0, atol=1e-9)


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


