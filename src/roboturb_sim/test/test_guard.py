"""The driver's guard, brakes and motion checks (ARCHITECTURE.md v3, "The driver's guard"),
checked against an independent forward kinematics of the URDF (ElementTree + scipy)."""

import dataclasses

import numpy as np
import pytest

from roboturb_description.model import limit_arrays
from roboturb_description.scene import default_scene_path, load_scene
from roboturb_description.urdf import urdf_chain, urdf_from_model
from roboturb_description.volumes import arm_volumes, watched_points
from roboturb_msgs_py.interpolation import acceleration_peaks, trajectory_segments
from roboturb_msgs_py.params import specs_of
from roboturb_sim.arm import roboturb_arm
from roboturb_sim.driver import (
    EXECUTING,
    FAULT,
    IDLE,
    DriverSettings,
    TrajectoryRejected,
    hold_plan,
)
from roboturb_sim.dynamics import mass_matrix
from roboturb_sim.guard import acceleration_peak, check_motion, guard_geometry, scan_motion

ARM = roboturb_arm()
KIN = ARM.kin
LIM = limit_arrays(KIN)
# the default channel with both walls as planes (the default scene's curved walls: the
# 'default' case below and test/test_guard_graph.py)
SCENE = load_scene(default_scene_path('scene_planes.yaml'))
GEOMETRY = guard_geometry(SCENE, KIN)
Q0 = ARM.q0
URDF = urdf_from_model(KIN)
# the watched points: the monitored points and the ends of the scene's link capsules (radius)
CHAINS = [(m.name, urdf_chain(URDF, m.link), m.xyz, m.radius)
          for m in watched_points(SCENE, KIN)]
TIP = urdf_chain(URDF, 'torch_tip')
# both ends 60 mm clear of every wall; the straight joint-space move between them swings the
# wrist 54 mm through the band (found by a search, checked below)
QA = np.array([0.468, 0.0, -0.381, 0.263, 0.0, 0.0, -0.385])
QB = np.array([0.468, 0.0, -1.794, -0.744, 0.0, 0.0, -0.385])


def clearance(q):
    """Smallest clearance of a watched point to a wall at q (its distance less its capsule's
    radius), by the URDF's own kinematics."""
    return min(float(w.distance((T(q) @ np.r_[xyz, 1.0])[:3])) - r
               for _, T, xyz, r in CHAINS for w in SCENE.planes)


def driver(q0=Q0, geometry=GEOMETRY, **settings):
    return ARM.driver(DriverSettings(**settings), q0, geometry)


def rest_to_rest(q_from, q_to, T, t):
    s = np.clip(t / T, 0.0, 1.0)
    return q_from + (q_to - q_from) * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)[:, None]


def test_the_swing_is_clear_at_its_ends_and_crosses_a_wall_between_them():
    path = rest_to_rest(QA, QB, 1.0, np.linspace(0, 1, 201))
    d = np.array([clearance(q) for q in path])
    assert d[0] > SCENE.distmin and d[-1] > SCENE.distmin and d.min() < -0.04


@pytest.mark.parametrize('points', [1, 2])
def test_a_motion_clear_at_its_points_is_refused_where_it_crosses_a_wall_between_them(points):
    """One point (the segment from the posture now) or two (the segment between them)."""
    d = driver(QA)
    T = 2.0
    t = [T] if points == 1 else [0.5, 0.5 + T]
    q = [QB] if points == 1 else [QA, QB]
    with pytest.raises(TrajectoryRejected) as e:
        d.accept(d.names, t, np.array(q), np.zeros((points, 7)), np.zeros((points, 7)))
    assert d.state == IDLE
    reason = str(e.value)
    assert 'from band' in reason and 'below 29.0 mm' in reason
    # the first time the URDF kinematics of the same quintic comes below the threshold:
    # bracketed on 201 samples (10 ms apart), then bisected to 1 us
    threshold = SCENE.distmin - DriverSettings().guard_tolerance

    def below(s):
        return clearance(rest_to_rest(QA, QB, T, np.array([s]))[0]) < threshold
    tt = np.linspace(0.0, T, 201)
    k = next(k for k, s in enumerate(tt) if below(s))
    lo, hi = tt[k - 1], tt[k]
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if below(mid) else (mid, hi)
    t_cross = hi + (t[0] if points == 2 else 0.0)
    t_said = float(reason.split('at t = ')[1].split(' s')[0])
    assert abs(t_said - t_cross) < 0.01, (t_said, t_cross)
    # the point named is the one that crosses there
    q_cross = rest_to_rest(QA, QB, T, np.array([t_said - (t[0] if points == 2 else 0.0)]))[0]
    band = next(w for w in SCENE.planes if w.name == 'band')
    by_point = {name: float(band.distance((F(q_cross) @ np.r_[xyz, 1.0])[:3])) - r
                for name, F, xyz, r in CHAINS}
    assert reason.split(' at ')[0] == min(by_point, key=by_point.get)


def _band_scene():
    """The default scene with its band a cylinder (1.2 m, the arm inside) tangent to it."""
    from roboturb_description.scene import Cylinder
    band = next(w for w in SCENE.planes if w.name == 'band')
    return dataclasses.replace(SCENE, planes=[w for w in SCENE.planes if w is not band],
                               cylinders=[Cylinder('band', band.point + [0.3, 1.2, 0.0],
                                                   [0, 0, 1], 1.2)])


def _post_and_mesh_scene():
    """The default scene's links and points with a post (a cylinder the arm is outside of) and
    a curved sheet of triangles above the arm for walls: each capsule is one sliding segment."""
    from roboturb_description.scene import Cylinder, Mesh
    x, y = np.meshgrid(np.linspace(-0.2, 0.6, 9), np.linspace(-0.2, 0.6, 9))
    V = np.stack([x, y, 0.4 + 0.1 * np.sin(3 * x) * np.cos(2 * y)], -1).reshape(-1, 3)
    F = [[a, a + 9, a + 1] for i in range(8) for a in range(i * 9, i * 9 + 8)]
    F += [[a + 1, a + 9, a + 10] for i in range(8) for a in range(i * 9, i * 9 + 8)]
    post = Cylinder('post', [0.24, 0.2, 0.0], [0.1, 0.0, 1.0], 0.02, 'outside')
    return dataclasses.replace(SCENE, planes=[], cylinders=[post],
                               meshes=[Mesh('sheet', 'sheet', V, np.array(F))])


@pytest.mark.parametrize('kind', ['planes', 'band', 'post_and_mesh', 'default'])
def test_the_guard_s_clearance_is_the_capsules_own(kind):
    """The guard's clearance is the smallest clearance of the capsules the scene names, each a
    segment placed by the URDF's kinematics and measured by roboturb_description.distance, and
    of the monitored points, at random postures; the pair it names is that capsule (an end of
    it, with planes and bands) or that point. With a band (a cylinder the arm is inside: a
    capsule's farthest point from the axis is an end), and with a post and a mesh (the
    capsule's nearest point can be inside it: the guard watches the whole segment)."""
    from roboturb_description.distance import clearance
    scene = {'planes': SCENE, 'band': _band_scene(), 'post_and_mesh': _post_and_mesh_scene(),
             'default': load_scene(None)}[kind]
    caps = {c.name: c for c in arm_volumes(KIN)}
    d = driver(geometry=guard_geometry(scene, KIN))
    names = set()
    for q in np.random.default_rng(5).uniform(-1.0, 1.0, (30, 7)) + Q0:
        best, name = np.inf, ''
        for link in scene.links:
            c = caps[link]
            T = urdf_chain(URDF, c.link)(q)
            a, b = (T @ np.r_[c.a, 1.0])[:3], (T @ np.r_[c.b, 1.0])[:3]
            for w in scene.obstacles:
                v = float(clearance(a, b, c.radius, w).distance[0])
                if v < best:
                    best, name = v, link
        for m in scene.monitored:
            x = (urdf_chain(URDF, m.link)(q) @ np.r_[m.xyz, 1.0])[:3]
            for w in scene.obstacles:
                if float(clearance(x, x, 0.0, w).distance[0]) < best:
                    best, name = float(clearance(x, x, 0.0, w).distance[0]), m.name
        got, point, wall = d.clearance(q)
        assert got == pytest.approx(best, abs=1e-12)
        assert point.split(':')[0] == name
        names.add(wall)
    if kind in ('post_and_mesh', 'default'):
        assert {w.name for w in scene.obstacles} <= names


def test_the_check_samples_the_tool_at_most_one_millimetre_apart():
    times = np.array([0.0, 2.0])
    z = np.zeros((2, 7))
    coeffs = trajectory_segments(times, np.stack([QA, QA + np.array([0.1, 0, 0.3, -0.2, 0.5,
                                                                     0.4, 1.0])]), z, z)
    out = np.zeros(7)
    n = scan_motion(times, coeffs, ARM.plant.arrays(), GEOMETRY.arrays(),
                    (LIM['lower'], LIM['upper'], LIM['velocity'], LIM['acceleration']),
                    np.concatenate([[1e-3, -np.inf, -np.inf], GEOMETRY.tool_offset]), out)
    # the path length of the tool and of every monitored point, by the URDF, densely
    tt = np.linspace(0.0, 2.0, 20001)
    c = coeffs[0]
    q = sum(c[i][None] * tt[:, None] ** i for i in range(6))
    tips = np.array([TIP(x)[:3, 3] for x in q[::10]])
    length = np.linalg.norm(np.diff(tips, axis=0), axis=1).sum()
    assert length / 1e-3 <= n < 5 * length / 1e-3 + 10


def test_the_exact_acceleration_peak_of_a_quintic_matches_dense_sampling():
    rng = np.random.default_rng(4)
    S = 300
    T = rng.uniform(0.01, 2.0, S)
    times = np.concatenate([[0.0], np.cumsum(T)])
    q, v, a = (rng.normal(0, s, (S + 1, 7)) for s in (0.3, 1.0, 10.0))
    coeffs = trajectory_segments(times, q, v, a)
    peak_np, _ = acceleration_peaks(T, coeffs)
    u = np.linspace(0.0, 1.0, 20001)
    for s in range(0, S, 7):
        c = coeffs[s]
        tau = T[s] * u[:, None]
        dense = np.abs(2 * c[2] + tau * (6 * c[3] + tau * (12 * c[4] + tau * 20 * c[5])))
        for j in range(7):
            peak, _ = acceleration_peak(c, T[s], j)
            assert peak == pytest.approx(peak_np[s, j], rel=1e-12)
            assert dense[:, j].max() <= peak * (1 + 1e-12)
            assert dense[:, j].max() >= peak * (1 - 1e-6)


def test_acceleration_beyond_the_limit_is_refused_naming_joint_and_time():
    d = driver(QA)
    t = 0.1 * np.arange(1, 21)
    q = np.tile(QA, (20, 1))
    qd = np.zeros((20, 7))
    qd[1:-1:2, 4], qd[2:-1:2, 4] = 3.5, -3.5          # alternating +-3.5 rad/s on joint_5
    with pytest.raises(TrajectoryRejected, match=r'joint_5 acceleration [\d.]+ above its limit '
                                                 r'40 at t = 0\.\d+ s'):
        d.accept(d.names, t, q, qd, np.zeros((20, 7)))


def _reach_stop(d, n_steps):
    """Advance one control period at a time; (clearance by the URDF per step, states)."""
    ds, states = [], []
    for _ in range(n_steps):
        d.advance(1.0 / d.settings.control_rate)
        ds.append(clearance(d.q))
        states.append(d.state)
        if d.state == FAULT:
            break
    return np.array(ds), states


def test_a_wall_moved_into_the_running_arm_s_path_stops_it_within_one_control_period():
    q_from = Q0.copy()
    q_from[0] = 0.35                                   # the elbow 0.16 m off the band
    q_to = q_from.copy()
    q_to[0] = 0.10                                     # the rail runs it through the band
    d = driver(q_from, geometry=guard_geometry(None, KIN))
    d.accept(d.names, [3.0], q_to[None], np.zeros((1, 7)), np.zeros((1, 7)))
    d.advance(0.2)
    assert d.state == EXECUTING
    d.set_geometry(GEOMETRY)                           # the scene changes under the motion
    ds, states = _reach_stop(d, 4000)
    margin = SCENE.distmin / 2
    # the upper arm's capsule (its end at the elbow, 20 mm round it) reaches the band first
    assert states[-1] == FAULT and 'protective stop: arm:b' in d.last_error
    assert ds[-1] < margin <= ds[-2]                  # stopped in the period that crossed it
    q_stop = d.q.copy()
    d.advance(2.0)                                     # the brakes hold it there
    assert np.array_equal(d.q, q_stop) and not d.qd.any()
    # a new trajectory may take it away from the wall, not nearer
    nearer = q_stop - np.array([0.01, 0, 0, 0, 0, 0, 0])
    with pytest.raises(TrajectoryRejected, match='from band'):
        d.accept(d.names, [2.0], nearer[None])
    assert d.state == FAULT
    note = d.accept(d.names, [2.0], q_from[None])
    assert 'lifted the fault (protective stop' in note and d.state == EXECUTING


def _ranges():
    """(name, value) over every declared driver parameter's range: both ends and the middle
    of numbers, every choice of strings, both booleans."""
    out = []
    for s in specs_of(DriverSettings):
        if isinstance(s.default, bool):
            out += [(s.name, True), (s.name, False)]
        elif s.name == 'controller':
            out += [(s.name, v) for v in ('eq_3_17', 'eq_3_20', 'pd', 'linearizing')]
        elif s.name in ('control_mode', 'surface_shape'):
            out += [(s.name, v) for v in (('position', 'hybrid', 'impedance')
                                          if s.name == 'control_mode' else ('plane', 'blade'))]
        elif isinstance(s.default, tuple):
            out += [(s.name, tuple(float(v) for v in np.full(len(s.default), x)))
                    for x in (s.low, s.high)]
        elif s.low is not None:
            out += [(s.name, type(s.default)(v)) for v in (s.low, s.high, (s.low + s.high) / 2)]
    return out


@pytest.mark.parametrize('faulted', [False, True])
def test_no_parameter_value_moves_a_held_arm(faulted):
    """Every value of every parameter, one at a time and accumulated, on an idle (or faulted)
    driver: the brakes keep the posture to the bit, no joint leaves its limits."""
    d = driver(Q0)
    if faulted:
        d.plan = hold_plan(LIM['upper'] + 0.1, d.t, 10.0)     # a reference past the limits
        d.state = EXECUTING
        d.advance(1.0)
        assert d.state == FAULT
    q_held = d.q.copy()
    assert np.all(q_held >= LIM['lower']) and np.all(q_held <= LIM['upper'])
    refused = accepted = 0
    for name, value in _ranges():
        for base in (DriverSettings(), d.settings):             # one at a time, in sequence
            s = dataclasses.replace(base, **{name: value})
            reason = d.settings_refusal(s)
            if reason:
                refused += 1
                continue
            d.configure(s)
            accepted += 1
            d.advance(0.05)
            assert np.abs(d.q - q_held).max() < 1e-4, (name, value)
    assert accepted > 100 and refused > 0
    assert np.array_equal(d.q, q_held) and not d.qd.any()


@pytest.mark.parametrize('setting, joint', [
    ({'kp': 1e6}, 'joint_1'), ({'kd': 1e4}, 'joint_1'), ({'kp': 0.0}, 'joint_1'),
    ({'controller': 'eq_3_20'}, 'joint_7'), ({'control_rate': 10.0}, 'joint_1')])
def test_an_unstable_control_law_is_refused_with_its_reason(setting, joint):
    """The sampled error dynamics' spectral radius, against a simulation of the sampled loop
    on a double integrator (the law's error dynamics): it grows exactly where refused."""
    d = driver(Q0)
    s = dataclasses.replace(d.settings, **setting)
    reason = d.settings_refusal(s)
    assert reason and f'error dynamics of {joint} are not stable' in reason
    with pytest.raises(ValueError, match='cannot hold the arm'):
        d.configure(s)
    a, b = s.kp, s.kd
    if s.controller == 'eq_3_20':
        D = mass_matrix(ARM.plant, Q0)[6, 6]
        a, b = a / D, b / D
    e, v, dt = 1e-6, 0.0, 1.0 / s.control_rate
    for _ in range(200):                   # zero-order hold: the acceleration held a period
        acc = -a * e - b * v
        e, v = e + v * dt + acc * dt * dt / 2, v + acc * dt
        if abs(e) > 1.0:
            break
    assert abs(e) >= 1e-6 * 0.999          # the error does not die out


def test_a_stable_law_that_does_not_hold_the_arm_at_rest_keeps_the_brakes_on():
    """The controller's masses 10 % of the plant's: a stable loop that sags under gravity."""
    d = driver(Q0)
    d.configure(dataclasses.replace(d.settings, controller_mass_error=-0.9))
    d.advance(1.0)
    q_held = d.q.copy()
    with pytest.raises(TrajectoryRejected, match='does not hold the arm at rest'):
        d.accept(d.names, [3.0], (Q0 + 0.05)[None])
    d.advance(1.0)
    assert np.array_equal(d.q, q_held) and d.state == IDLE


def test_the_default_control_law_releases_the_brakes_and_tracks():
    d = driver(Q0)
    d.accept(d.names, [3.0], (Q0 + np.array([0.02, 0.01, 0.05, -0.05, 0.1, 0.05, 0.1]))[None])
    for _ in range(400):
        d.advance(0.01)
    assert d.state == IDLE, d.last_error


def test_the_control_law_changes_only_while_the_arm_is_held():
    d = driver(Q0)
    d.accept(d.names, [3.0], (Q0 + 0.02)[None])
    d.advance(0.5)
    reason = d.settings_refusal(dataclasses.replace(d.settings, kp=100.0))
    assert reason and 'kp change only while the arm is held' in reason


def test_a_position_limit_is_never_crossed():
    """A reference beyond the limits (set past the checks): the step that would cross is not
    taken, the arm stops inside its limits."""
    d = driver(Q0, guard=False)
    d.plan = hold_plan(Q0, d.t, 10.0)
    d.plan.coeffs[0, 1, 4] = 0.5                       # joint_5 ramps at 0.5 rad/s past +3
    d.plan.final[4] = Q0[4] + 5.0
    d.state = EXECUTING
    peak = -np.inf
    for _ in range(5000):
        d.advance(0.002)
        peak = max(peak, d.q[4])
        if d.state == FAULT:
            break
    assert d.state == FAULT and 'position limit' in d.last_error
    assert peak <= LIM['upper'][4]


def test_check_motion_reports_velocity_and_position_limits_between_points():
    times = np.array([0.0, 1.0])
    q = np.stack([Q0, Q0 + np.array([0, 0, 3.0, 0, 0, 0, 0])])
    z = np.zeros((2, 7))               # at rest at both points: 5.6 rad/s halfway (1.875 x 3)
    coeffs = trajectory_segments(times, q, z, z)
    found, _ = check_motion(times, coeffs, ARM.plant.arrays(), GEOMETRY,
                            (LIM['lower'], LIM['upper'], LIM['velocity'],
                             np.full(7, np.inf)), None, joint_names=KIN.joint_names)
    assert found is not None and 'joint_3 velocity' in found.reason


@pytest.mark.parametrize('scene', ['planes', 'default'])
def test_a_watched_point_moves_no_farther_than_the_joint_reach_bound(scene):
    """GuardGeometry.reach (guard.joint_reach), the bound by which the stop skips the checks
    it does not need, against the URDF's own kinematics of both ends of every watched point:
    random motions and single-joint ones from random postures."""
    scn = SCENE if scene == 'planes' else load_scene(None)
    reach = guard_geometry(scn, KIN).reach
    ends = [(urdf_chain(URDF, m.link), np.r_[m.xyz, 1.0], np.r_[m.end_b, 1.0])
            for m in watched_points(scn, KIN)]
    rng = np.random.default_rng(11)
    lo, hi = LIM['lower'], LIM['upper']
    worst = 0.0
    for k in range(300):
        qa = rng.uniform(lo, hi)
        step = rng.normal(0.0, 0.3, 7) * (hi - lo) / 2
        if k % 2:
            step *= np.eye(7)[k % 7]                    # one joint alone
        qb = np.clip(qa + step, lo, hi)
        bound = np.abs(qb - qa) @ reach
        for T, a, b in ends:
            Ta, Tb = T(qa), T(qb)
            moved = max(np.linalg.norm(Tb @ a - Ta @ a), np.linalg.norm(Tb @ b - Ta @ b))
            assert moved <= bound + 1e-12, (k, moved, bound)
            worst = max(worst, moved / bound)
    assert worst > 0.5                                 # a bound, not a wall of its own


def test_the_stop_that_skips_needless_checks_stops_in_the_control_step_every_check_would():
    """The loop computes the clearance again only once the watched points may have moved by
    what the last computation left above the margin: the same wall moved into the running
    arm's path as above stops it at the same step, time and distance as a guard that
    computes it at every step (a geometry without its reach)."""
    q_from = Q0.copy()
    q_from[0] = 0.35
    q_to = q_from.copy()
    q_to[0] = 0.10
    stops = []
    for geometry in (GEOMETRY, dataclasses.replace(GEOMETRY, reach=np.zeros(0))):
        d = driver(q_from, geometry=guard_geometry(None, KIN))
        d.accept(d.names, [3.0], q_to[None], np.zeros((1, 7)), np.zeros((1, 7)))
        d.advance(0.2)
        d.set_geometry(geometry)
        d.advance(0.3)                                 # clear: the clearance left carries
        left = d.guard_state[3]
        d.advance(4.0)                                 # one call: thousands of steps
        stops.append((d.state, d.t, d.q.copy(), d.guard_state[1:3].copy(), left))
    (state, t, q, at, left), (state_all, t_all, q_all, at_all, _) = stops
    assert state == state_all == FAULT and 'protective stop' in d.last_error
    assert t == t_all and np.array_equal(q, q_all) and np.array_equal(at, at_all)
    assert left > 0.0                                  # checks were skipped


@pytest.mark.parametrize('scene', ['planes', 'default'])
def test_random_motions_stop_where_a_guard_computing_at_every_step_stops_them(scene):
    """Twenty random motions about the initial posture, each moved into the scene's walls as
    above and run in one call: with the reach, and without it (the clearance computed at every
    step), the same final state, time and posture, stopped or not."""
    scn = SCENE if scene == 'planes' else load_scene(None)
    geometry = guard_geometry(scn, KIN)
    every_step = dataclasses.replace(geometry, reach=np.zeros(0))
    lo, hi = LIM['lower'] + 0.05, LIM['upper'] - 0.05
    spread = np.r_[0.3, 1, 1, 1, 1, 1, 1]
    rng = np.random.default_rng(5)
    stopped = 0
    for _ in range(20):
        qa = np.clip(Q0 + rng.normal(0.0, 0.3, 7) * spread, lo, hi)
        qb = np.clip(qa + rng.normal(0.0, 0.6, 7) * spread, lo, hi)
        outcomes = []
        for geo in (geometry, every_step):
            d = driver(qa, geometry=guard_geometry(None, KIN))
            d.accept(d.names, [4.0], qb[None], np.zeros((1, 7)), np.zeros((1, 7)))
            d.set_geometry(geo)
            d.advance(5.0)
            outcomes.append((d.state, d.t, d.q.copy(), d.last_error))
        (state, t, q, why), (state_all, t_all, q_all, why_all) = outcomes
        assert state == state_all and t == t_all and np.array_equal(q, q_all)
        assert why == why_all
        stopped += 'protective stop' in why
    assert stopped >= 5                               # motions that met a wall among them
