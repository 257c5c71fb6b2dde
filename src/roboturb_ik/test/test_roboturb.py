"""The Roboturb solver (seed 001, §4.4, §6.3.2, §7.1, §7.3) against independent references."""

import functools
import tempfile
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from serpentine import plane_for_bead, serpentine_poses

from roboturb_description.model import initial_configuration
from roboturb_description.urdf import urdf_forward_kinematics, urdf_from_model
from roboturb_ik import collision_kernel, network_kernel
from roboturb_ik.activation import activation_schedule
from roboturb_ik.activation_metrics import activation_jump, switch_velocity_change
from roboturb_ik.chains import p3r3
from roboturb_ik.network import KinematicNetwork, Partition
from roboturb_ik.roboturb import (
    MODE_COLLISION,
    MODE_FREE,
    N_STATE,
    Q_TRAJ,
    IKError,
    RoboturbIK,
    SolverSettings,
    collision_plane,
)
from roboturb_ik.solver_state import SolverState, close_3p3r


def six_d(**kw) -> SolverSettings:
    """The thesis's 6-D task (the tool's x on the path's): the tests below compare with it."""
    return SolverSettings(torch_axis_free=False, **kw)


def _ik6(**kw) -> RoboturbIK:
    return RoboturbIK(settings=six_d(), **kw)


IK = _ik6()
Q0 = np.array(initial_configuration(IK.model))


@functools.lru_cache(maxsize=1)
def urdf_path() -> Path:
    """The URDF generated from the model data, written once to a temporary file."""
    path = Path(tempfile.mkdtemp()) / 'roboturb.urdf'
    path.write_text(urdf_from_model(IK.model))
    return path


def urdf_fk(path: Path, q: np.ndarray) -> np.ndarray:
    """Independent FK: the URDF parsed with ElementTree, rotations by scipy."""
    return urdf_forward_kinematics(path.read_text(), q)


POSES, TIMES, BEAD = serpentine_poses(IK.tool_pose(Q0))


@pytest.fixture(scope='module')
def free():
    """The serpentine path solved in free mode (shared by the tests of this module)."""
    return IK.solve(POSES, TIMES, Q0)


def test_solver_fk_equals_the_urdf_fk():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.uniform(-1.2, 1.2, 7)
        np.testing.assert_allclose(urdf_fk(urdf_path(), q), IK.tool_pose(q), atol=1e-12)


def test_compiled_network_equals_the_generic_network():
    rng = np.random.default_rng(5)
    for kind in (MODE_FREE, MODE_COLLISION):
        for _ in range(5):
            q7 = Q0 + rng.normal(scale=0.3, size=7)
            st = SolverState(IK.tool_pose(Q0))
            IK.plane = collision_plane([0.2, 0, 0], [-1, 0, 0])
            IK._set_mode(st, kind, q7, None)
            st.q[Q_TRAJ] = close_3p3r(st.T_tb, IK.tool_pose(q7))
            net, part = IK.reference_network(st.q.copy(), kind, st.T_tb, st.T_cb)
            q = st.q + rng.normal(scale=1e-3, size=N_STATE)     # open the circuits a little
            ev = net.evaluate(q)
            N, qe, Ne = np.empty((12, N_STATE)), np.empty(12), np.empty((12, 12))
            B = np.empty((8, 4, 4))
            net_k = IK._kernel_net(st)
            network_kernel.evaluate(q, IK._robot, net_k, N, qe, Ne, B)
            np.testing.assert_allclose(N, ev.N, atol=1e-13)
            np.testing.assert_allclose(qe, ev.qe.reshape(-1), atol=1e-13)
            np.testing.assert_allclose(Ne, ev.Ne, atol=1e-13)
            assert list(part.p) == list(net_k.prim) and list(part.s) == list(net_k.sec)
    IK.plane = None


def test_compiled_solve_equals_lapack_and_reports_singular_matrices():
    """The kernel's Gaussian elimination against numpy's LAPACK solve on well and badly
    conditioned 12x12 matrices; an exactly singular matrix or mismatched sizes are reported,
    not solved."""
    rng = np.random.default_rng(11)
    LU, piv, x = np.empty(144), np.empty(12, dtype=np.int64), np.empty(12)
    for scale in (1.0, 1e-4, 1e4):
        for _ in range(20):
            U, _, Vt = np.linalg.svd(rng.normal(size=(12, 12)))
            A = U @ np.diag(np.geomspace(1.0, scale * 1e-6, 12)) @ Vt
            b = rng.normal(size=12)
            assert network_kernel.lu_solve(A, b, LU, piv, x)
            ref = np.linalg.solve(A, b)
            # backward stable as LAPACK: the residual at round-off of |A| |x|, and x as close
            # to LAPACK's as the condition number allows
            assert np.linalg.norm(A @ x - b) <= 1e-14 * np.linalg.norm(A, 2) * np.linalg.norm(x)
            cond = np.linalg.cond(A)
            assert np.linalg.norm(x - ref) <= 1e-14 * cond * np.linalg.norm(ref)
    A = rng.normal(size=(12, 12))
    A[5] = 0.0
    assert not network_kernel.lu_solve(A, rng.normal(size=12), LU, piv, x)
    assert not network_kernel.lu_solve(np.ones((11, 12)), np.ones(11), LU, piv, x)  # not square
    assert not network_kernel.lu_solve(np.eye(12), np.ones(11), LU, piv, x)       # b too short
    assert network_kernel.lu_solve(np.eye(6) * 2.0, np.ones(6), LU, piv, x)       # any size
    np.testing.assert_array_equal(x[:6], 0.5)


def test_davies_jacobian_of_the_roboturb_equals_finite_differences():
    rng = np.random.default_rng(8)
    for _ in range(10):
        q7 = Q0 + rng.normal(scale=0.4, size=7)
        st = SolverState(IK.tool_pose(q7))
        IK._set_mode(st, MODE_FREE, q7, None)
        st.q[Q_TRAJ] = close_3p3r(st.T_tb, IK.tool_pose(q7))
        # the robot and the trajectory chain alone, one circuit: J (6 x 7)
        tj, _ = p3r3('traj_', IK.model.root, IK.model.tool_parent, st.T_tb)
        net = KinematicNetwork(IK.model.joints + tj, IK.model.root, st.q[:13], cuts=['traj_rz'])
        J = Partition(net, [f'traj_{j}' for j in ('px', 'py', 'pz', 'rx', 'ry', 'rz')],
                      square=False).jacobian(net.evaluate(st.q[:13]).N)[:, :7]
        fd = np.empty((6, 7))
        for k in range(7):
            d = np.zeros(7)
            d[k] = 1e-6
            fd[:, k] = (close_3p3r(st.T_tb, IK.tool_pose(q7 + d))
                        - close_3p3r(st.T_tb, IK.tool_pose(q7 - d))) / 2e-6
        np.testing.assert_allclose(J, fd, atol=1e-7)


def test_free_mode_follows_the_path_closes_both_circuits_and_rail_follows_eq_7_1(free):
    r = free
    assert r.max_closure <= 1e-9
    assert (r.mode == MODE_FREE).all() and not r.switches
    pos_err = rot_err = 0.0
    for i in range(0, len(POSES), 3):
        T = urdf_fk(urdf_path(), r.q[i])
        pos_err = max(pos_err, np.linalg.norm(T[:3, 3] - POSES[i][:3, 3]))
        rot_err = max(rot_err, Rotation.from_matrix(T[:3, :3].T @ POSES[i][:3, :3]).magnitude())
    assert pos_err <= 1e-6 and rot_err <= 1e-6
    # eq. 7.1: the rail moves by the projection of the tool displacement on the long direction.
    d = IK.settings.long_axis
    tool = np.array([IK.tool_pose(q)[:3, 3] for q in r.q])
    np.testing.assert_allclose(np.diff(r.q[:, 0]), np.diff(tool, axis=0) @ d, atol=1e-9)
    assert np.all(np.isfinite(r.qd)) and np.all(np.isfinite(r.qdd))
    assert r.cond.max() < 1e4


def _collision_run(free, normal, first_bead=7):
    elbow = np.array([IK.elbow_point(q) for q in free.q])
    distmin = IK.settings.distmin
    plane = plane_for_bead(elbow, BEAD, first_bead, normal, distmin)
    ik = RoboturbIK(plane=plane, settings=six_d(smooth_activation=False))  # thesis's
    # Start where the free solution starts: the plane is placed for the path, not for Q0.
    return ik, ik.solve(POSES, TIMES, free.q[0]), plane


def test_collision_plane_keeps_the_elbow_at_distmin_from_the_7th_bead(free):
    ik, r, plane = _collision_run(free, [-1.0, 0.0, 0.0])
    distmin = ik.settings.distmin
    assert r.max_closure <= 1e-9
    assert r.elbow_distance.min() >= distmin - 1e-6
    first = r.switches[0]
    assert first[1] == 'collision' and BEAD[first[0]] == 7
    assert (r.mode[BEAD < 7] == MODE_FREE).all() and (r.mode == MODE_COLLISION).any()
    # In collision the elbow sits on Distmin; the tool still follows the path.
    on = r.mode == MODE_COLLISION
    np.testing.assert_allclose(r.elbow_distance[on], distmin, atol=1e-9)
    for i in np.flatnonzero(on)[::25]:
        np.testing.assert_allclose(ik.tool_pose(r.q[i])[:3, 3], POSES[i][:3, 3], atol=1e-9)
    # The free solution would have crossed Distmin there.
    free_d = np.array([plane.distance(IK.elbow_point(q)) for q in free.q])
    assert free_d[on].min() < distmin


def test_with_a_vertical_plane_joint_2_moves_as_without_it(free):
    ik, r, _ = _collision_run(free, [-1.0, 0.0, 0.0])
    dev = np.abs(r.q[:, 1] - free.q[:, 1]).max()
    others = np.abs(r.q - free.q).max(axis=0)
    # Joint 2 (the shoulder about the rail) does not move at all: the deviation found here is
    # 6e-13 rad (rounding), against tens of mrad on the joints that carry the avoidance. With
    # this geometry the tool height fixes joint 2 alone; the elbow's distance to a plane whose
    # normal is horizontal is adjusted by the rail and joints 3, 4.
    assert dev < 1e-9
    assert others[[0, 2, 3]].min() > 1e-2


@pytest.mark.parametrize('case', ['unreachable', 'cap', 'times', 'limits', 'nan', 'singular'])
def test_failures_name_the_point_and_the_reason(case):
    poses, t = POSES[:50].copy(), TIMES[:50].copy()
    ik = RoboturbIK(settings=six_d())
    if case == 'unreachable':
        poses[30, 0, 3] = 2.0
        with pytest.raises(IKError, match=r'layer 3, point 30: unreachable pose'):
            ik.solve(poses, t, Q0, layer=3)
    elif case == 'cap':
        ik = RoboturbIK(settings=six_d(max_iterations=1, closure_tolerance=1e-15))
        with pytest.raises(IKError, match=r'point 0: iteration cap reached.*approaching'):
            ik.solve(poses, t, Q0)
    elif case == 'times':
        t[20] = t[19]
        with pytest.raises(IKError, match=r'point 20: times not strictly increasing'):
            ik.solve(poses, t, Q0)
    elif case == 'limits':
        ik.model.limits['joint_1'].upper = 0.05
        with pytest.raises(IKError, match=r'joint_1 = .* outside its limits'):
            ik.solve(poses, t, Q0)
    elif case == 'nan':
        poses[7, 1, 1] = np.nan
        with pytest.raises(IKError, match=r'point 7: target pose is not finite'):
            ik.solve(poses, t, Q0)
    else:
        # a condition-number threshold below this path's (about 20) marks N_s singular
        ik = RoboturbIK(settings=six_d(cond_max=5.0))
        with pytest.raises(IKError, match=r'layer 1, point 0: N_s singular: condition number'):
            ik.solve(poses, t, Q0, layer=1)


# --- several walls and monitored points (issue: collision avoidance in a channel) -------------

def _scene(walls, points=(('elbow', 'arm', (0.15, 0.0, 0.0)),
                          ('wrist_centre', 'wrist_1', (0.0, 0.0, 0.0)),
                          ('torch_body', 'wrist_3', (0.0, 0.0, -0.15)))):
    from roboturb_description.scene import MonitoredPoint, Plane, Scene
    return Scene(0.03, [Plane(n, p, v) for n, p, v in walls],
                 [MonitoredPoint(n, link, np.array(xyz)) for n, link, xyz in points])


def test_self_motion_keeps_the_tool_and_moves_only_the_elbow():
    """The null space of the 6 x 7 tool Jacobian: the torch pose does not move (checked by FK
    along it), nor do the wrist centre and the torch body (a spherical wrist: fixed by the torch
    pose); the elbow moves along and across the rail, barely vertically."""
    ik = _ik6(scene=_scene([('w', (0.0, -1.0, 0.0), (0.0, 1.0, 0.0))]))
    for q in (Q0, Q0 + np.array([0.05, 0.1, -0.2, 0.3, 0.1, -0.2, 0.3])):
        v = ik.self_motion(q)
        np.testing.assert_allclose(v[1:], 0.0, atol=1e-6)
        assert np.hypot(v[0, 0], v[0, 1]) > 0.3
        # follow the self-motion for 1 mm of rail: the tool pose stays (to second order)
        h = 1e-3
        T0 = ik.tool_pose(q)
        q2 = q.copy()
        for _ in range(10):          # small steps along the (re-evaluated) null direction
            J_null = _null(ik, q2)
            q2 = q2 + (h / 10) * J_null
        assert np.linalg.norm(ik.tool_pose(q2)[:3, 3] - T0[:3, 3]) < 1e-6      # 2nd order
        assert np.linalg.norm(ik.monitored_points(q2)[0] - ik.monitored_points(q)[0]) > 3e-4


def _null(ik, q, h=1e-6):
    T0 = ik.tool_pose(q)

    def task(qq):
        T = ik.tool_pose(qq)
        return np.concatenate([T[:3, 3], Rotation.from_matrix(T0[:3, :3].T @ T[:3, :3])
                               .as_rotvec()])
    e0 = task(q)
    J = np.stack([(task(q + h * e) - e0) / h for e in np.eye(7)], axis=1)
    n = np.linalg.svd(J)[2][-1]
    return n / n[0]


def test_the_elbow_is_held_at_one_wall_while_the_others_are_kept(free):
    """A wall across the rail where the free elbow passes (its lowest rail position + 2 cm)
    and a far ceiling: the elbow held at Distmin over part of the path, every point of every
    wall at Distmin or more, the tool on the path, the circuits closed."""
    elbow = np.array([IK.elbow_point(q) for q in free.q])
    y = elbow[:, 1].min() + 0.02 - 0.03
    ik = _ik6(scene=_scene([('ceiling', (0.0, 0.0, elbow[:, 2].max() + 0.1),
                                   (0.0, 0.0, -1.0)), ('band', (0.0, y, 0.0), (0.0, 1.0, 0.0))]))
    r = ik.solve(POSES, TIMES, free.q[0])
    assert r.max_closure <= 1e-9
    assert np.nanmin(r.distances) >= ik.settings.distmin - 1e-9
    held = r.active[:, 0] >= 0
    assert held.mean() > 0.02 and {tuple(p) for p in r.active[held]} == {(0, 1)}
    assert r.distances[held, 0, 1].min() >= ik.settings.distmin - 1e-9
    for i in np.flatnonzero(held)[::10]:
        np.testing.assert_allclose(ik.tool_pose(r.q[i])[:3, 3], POSES[i][:3, 3], atol=1e-9)


def test_a_wall_at_the_wrist_has_no_posture_and_says_why(free):
    """The wrist centre is fixed by the torch pose: a wall closer than Distmin to where the path
    puts it (an independent check: the wrist centre of the free solution, computed from the
    target pose alone) is refused with the point, the wall and the reason."""
    R_tool, p_tool = POSES[:, :3, :3], POSES[:, :3, 3]
    T_lt = IK.model.T_tool
    # wrist centre = tip - R_tool R_lt^T t_lt (the last three joints intersect at the origin of
    # wrist_1 = wrist_3's origin)
    wc = p_tool - np.einsum('nij,j->ni', R_tool @ T_lt[:3, :3].T, T_lt[:3, 3])
    ik_w = _ik6(scene=_scene([('wall', (0.0, 0.0, 0.0), (1.0, 0.0, 0.0))],
                                   (('wrist_centre', 'wrist_1', (0.0, 0.0, 0.0)),)))
    np.testing.assert_allclose(wc, [ik_w.monitored_points(q)[0] for q in free.q], atol=1e-9)
    x = wc[:, 0].max() + 0.02            # 2 cm beyond its farthest reach: inside Distmin
    ik = _ik6(scene=_scene([('blade_b', (x, 0.0, 0.0), (-1.0, 0.0, 0.0))]))
    with pytest.raises(IKError, match=r"(wrist_centre|torch_body) / wall 'blade_b'.*"
                                      r"cannot hold it"):
        ik.solve(POSES, TIMES, free.q[0])


def test_the_elbow_on_two_walls_at_once_is_refused(free):
    """Two walls across each other where the elbow passes: one redundant joint cannot hold the
    elbow at both; the error names both pairs."""
    elbow = np.array([IK.elbow_point(q) for q in free.q])
    y = elbow[:, 1].min() + 0.02 - 0.03
    x = elbow[:, 0].min() + 0.02 - 0.03
    ik = _ik6(scene=_scene([('band', (0.0, y, 0.0), (0.0, 1.0, 0.0)),
                                  ('blade_b', (x, 0.0, 0.0), (1.0, 0.0, 0.0))]))
    with pytest.raises(IKError, match=r"both need the collision chain"):
        ik.solve(POSES, TIMES, free.q[0])


def test_activation_schedule_is_a_smooth_cover_of_the_push():
    """activation_schedule against its closed form: a push R = h at one instant t_p dilates
    to h - a (t - t_p)^2 / 2; the erosion with b = 2a (inf over s of it + b (t - s)^2 / 2,
    attained at s = 2t - t_p) gives h - a (t - t_p)^2 near t_p, rounded at its feet; W >= R,
    W <= the dilation, the change of W' per step within 2 a dt, and from the path's start
    W <= a t^2 / 2."""
    a, h = 0.05, 0.01
    t = np.arange(0.0, 6.0, 0.01)
    p = 300                                    # t_p = 3 s
    R = np.zeros((len(t), 1, 1))
    R[p] = h
    W = activation_schedule(t, R, a)[:, 0, 0]
    bump = h - 0.5 * a * (t - t[p]) ** 2
    assert np.all(W >= R[:, 0, 0] - 1e-15) and W[p] == pytest.approx(h, abs=1e-15)
    assert np.all(W <= np.maximum(bump, 0.0) + 1e-15)
    inner = np.abs(t - t[p]) < 0.5 * np.sqrt(h / a)
    np.testing.assert_allclose(W[inner], (h - a * (t - t[p]) ** 2)[inner], atol=1e-12)
    dv = np.abs(np.diff(np.diff(W) / 0.01))
    assert dv.max() <= 2 * a * 0.01 * 1.01 + 1e-12
    assert W[0] == 0.0 and W[-1] == 0.0
    # near the start the push cannot have begun earlier than the path
    R2 = np.zeros_like(R)
    R2[20] = h
    W2 = activation_schedule(t, R2, a)[:, 0, 0]
    assert np.all(W2 <= 0.5 * a * t ** 2 + 1e-15) and W2[20] < h


def test_a_dwell_counts_as_one_step_of_the_cover():
    """A path of 0.1 s steps with a 1 s dwell 0.4 s before a push: the cover is the one the
    same push gets on the path whose dwell takes 0.2 s (activation.cover_time): it begins
    before the dwell and rises across it as across a 0.2 s step. Built on the plan's own
    times (the closing alone, as before), it begins inside the dwell and meets the point
    after it 6 mm above the free distance at once."""
    from roboturb_ik.activation import _dilate, cover_time
    a, h = 0.05, 0.01
    t = np.r_[np.arange(0.0, 2.0, 0.1), 2.9 + np.arange(0.0, 2.0, 0.1)]  # 1.0 s from 1.9 s
    short = np.r_[np.arange(0.0, 2.0, 0.1), 2.1 + np.arange(0.0, 2.0, 0.1)]
    np.testing.assert_allclose(cover_time(t), short, atol=1e-12)
    np.testing.assert_array_equal(cover_time(short), short)
    R = np.zeros((len(t), 1, 1))
    R[24] = h
    W = activation_schedule(t, R, a)[:, 0, 0]
    np.testing.assert_allclose(W, activation_schedule(short, R, a)[:, 0, 0], atol=1e-15)
    assert np.all(W >= R[:, 0, 0] - 1e-15)
    k = 20                                       # the first point after the dwell
    plain = -_dilate(t, -_dilate(t, R, a), 2.0 * a)[:, 0, 0]
    assert plain[k - 1] == 0.0 and plain[k] == pytest.approx(0.006, abs=1e-12)
    assert W[k - 1] == pytest.approx(0.0005, abs=1e-12)
    assert W[k] - W[k - 1] == pytest.approx(0.0025, abs=1e-12)


def test_smooth_activation_follows_its_schedule_and_quarters_the_jump(free):
    """The same wall (across the rail, met by the elbow from bead 7), abrupt and smooth.
    Independent references from the free solution (forward kinematics): before its first
    activation the abrupt solution is the free one, so the free trial it records there is the
    free solution's distance, and it holds the point at Distmin at once; the smooth solution
    holds it on d + W (d the free solution's distance, W activation_schedule of its push)
    over its first held stretch wherever Distmin does not bind. The jump at activation (the
    joint velocity the collision chain adds on the step into its first point) and the raw
    change across the switch less the free solution's fall to at most a quarter (measured
    0.284 -> 0.006 and 0.281 -> 0.033 rad/s): the path's beads change in one sample, and the
    schedule starts the push before."""
    elbow = np.array([IK.elbow_point(q) for q in free.q])
    plane = plane_for_bead(elbow, BEAD, 7, [-1.0, 0.0, 0.0], IK.settings.distmin)
    d_free = np.array([plane.distance(e) for e in elbow])
    jump, raw = {}, {}
    for smooth in (False, True):
        ik = RoboturbIK(plane=plane, settings=six_d(smooth_activation=smooth))
        r = ik.solve(POSES, TIMES, free.q[0])
        s = ik.settings
        assert np.nanmin(r.elbow_distance) >= s.distmin - 1e-9
        assert r.max_closure <= 1e-9
        jump[smooth] = activation_jump(r.t, r.q, r.q_free_step, r.active)
        held = r.active[:, 0] >= 0
        on = list(np.flatnonzero(~held[:-1] & held[1:]) + 1)
        raw[smooth] = switch_velocity_change(r.t, r.q, on, free.t, free.q)
        k0 = on[0]
        np.testing.assert_allclose(r.q[:k0], free.q[:k0], atol=1e-9)
        if not smooth:
            np.testing.assert_allclose(r.free_distance[k0], d_free[k0], atol=1e-9)
            np.testing.assert_allclose(r.elbow_distance[k0], s.distmin, atol=1e-9)
        else:
            W = activation_schedule(TIMES, np.maximum(s.distmin - d_free, 0.0)[:, None, None],
                                    s.activation_accel)[:, 0, 0]
            # the first held stretch: until it ends the state is the free solution's, so the
            # look-ahead's free distances are d_free
            first = np.zeros_like(held)
            a = on[0]
            b = a + int(np.argmin(held[a:])) if not held[a:].all() else len(held)
            first[a:b] = True
            on_schedule = first & (W > 0) & (d_free + W > s.distmin + 1e-6)
            assert on_schedule.sum() >= 10
            np.testing.assert_allclose(r.elbow_distance[on_schedule],
                                       (d_free + W)[on_schedule], atol=1e-6)
    assert jump[False] > 0.05 and jump[True] <= 0.25 * jump[False], jump
    assert raw[True] <= 0.25 * raw[False], raw


def test_the_compiled_decision_makes_sub_steps_as_the_python_oracle():
    """A 10 cm transit that Algorithm 2 closes only in sub-steps (iteration cap 3): the free
    run stops before it, the compiled decision makes it in sub-steps, the run resumes; the
    joints, closure errors, iterations and modes are the Python oracle's to the bit."""
    from python_decision import PythonIK
    poses, t, _ = serpentine_poses(IK.tool_pose(Q0), beads=3, dx=0.004, length=0.05)
    poses[len(poses) // 2:, 0, 3] += 0.1
    a = RoboturbIK(settings=six_d(max_iterations=3)).solve(poses, t, Q0)
    b = PythonIK(settings=six_d(max_iterations=3)).solve(poses, t, Q0)
    half = len(poses) // 2
    assert a.iterations[half] > 3                      # sub-steps: more than one cap's worth
    assert a.iterations.max() <= 3 * 8
    for name in ('q', 'closure_pos', 'closure_rot', 'cond', 'iterations', 'mode'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def _channel_scene(free):
    """Two walls (a band across the rail 2 cm inside the free elbow's lowest rail position, a
    ceiling 0.1 m over its highest point) and three monitored points, as bench_ik.py's."""
    from roboturb_description.scene import MonitoredPoint, Plane, Scene
    elbow = np.array([IK.elbow_point(q) for q in free.q])
    band_y = elbow[:, 1].min() + 0.02 - IK.settings.distmin
    return Scene(IK.settings.distmin,
                 [Plane('band', [0.0, band_y, 0.0], [0, 1, 0]),
                  Plane('ceiling', [0.0, 0.0, elbow[:, 2].max() + 0.1], [0, 0, -1])],
                 [MonitoredPoint('elbow', 'arm', np.array([0.15, 0.0, 0.0])),
                  MonitoredPoint('wrist_centre', 'wrist_1', np.zeros(3)),
                  MonitoredPoint('torch_body', 'wrist_3', np.array([0.0, 0.0, -0.15]))])


@pytest.mark.parametrize('where', ['channel', 'plane', 'capsules'])
@pytest.mark.parametrize('smooth', [True, False])
def test_the_compiled_decision_is_the_python_oracle(free, where, smooth):
    """With walls, the compiled decision (decision_kernel.advance, Fig. 7.7) decides every
    point as the Python oracle (test/python_decision.py) does: the same joints, distances,
    held pairs, free trials and switches, to the bit; also with link capsules (their ends
    held at Distmin plus the radius), where a capsule's end is among the held points."""
    import dataclasses

    from python_decision import PythonIK
    if where == 'channel':
        walls = {'scene': _channel_scene(free)}
    elif where == 'capsules':
        walls = {'scene': dataclasses.replace(_channel_scene(free), links=['arm', 'forearm'])}
    else:
        elbow = np.array([IK.elbow_point(q) for q in free.q])
        walls = {'plane': plane_for_bead(elbow, BEAD, 7, [-1.0, 0.0, 0.0], IK.settings.distmin)}
    solved = [kind(settings=six_d(smooth_activation=smooth), **walls).solve(
        POSES, TIMES, free.q[0]) for kind in (RoboturbIK, PythonIK)]
    a, b = solved
    assert np.mean(a.active[:, 0] >= 0) > 0.02 and len(a.switches) >= 2   # both modes ran
    if where == 'capsules':
        held = {p for p in a.active[:, 0] if p >= 0}
        assert any(RoboturbIK(settings=six_d(), **walls).radii[p] > 0 for p in held), held
    assert a.switches == b.switches
    for name in ('q', 'closure_pos', 'closure_rot', 'cond', 'iterations', 'mode', 'distances',
                 'elbow_distance', 'active', 'free_distance', 'q_free_step'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def _band_scene(free):
    """The channel scene with its band plane replaced by a band of radius 1 m tangent to it,
    watching the upper arm's and forearm's capsules."""
    import dataclasses

    from roboturb_description.scene import Cylinder
    plane_scene = _channel_scene(free)
    band_plane = plane_scene.planes[0]
    elbow = np.array([IK.elbow_point(q) for q in free.q])
    R = 1.0
    band = Cylinder('band', [elbow[:, 0].mean(), band_plane.point[1] + R, 0.0], [0, 0, 1], R)
    return dataclasses.replace(plane_scene, planes=plane_scene.planes[1:], cylinders=[band],
                               links=['arm', 'forearm'])


@pytest.mark.parametrize('smooth', [True, False])
def test_a_band_holds_the_arm_on_its_curve(free, smooth):
    """A band (a cylinder of radius 1 m, the arm inside) tangent to the channel scene's band
    plane, with the upper arm's and forearm's capsules: the collision chain holds a capsule's
    end on the tangent plane where the point is now, the step corrected until its distance to
    the curved wall is the target (decision_kernel._on_the_band). Every watched point keeps
    the solver's distance in a scene (Distmin plus the execution margin) by the closed form
    (scene.Cylinder.distance less the radius) to 1e-9 m, the held ones touch it (the abrupt
    switch; smooth activation at the push's peaks); the compiled decision is the Python
    oracle's to 1e-12 (the same switches).
    """
    from python_decision import PythonIK
    scene = _band_scene(free)
    band = scene.cylinders[0]
    settings = six_d(smooth_activation=smooth, execution_margin=5e-4)
    a, b = (kind(settings=settings, scene=scene).solve(POSES, TIMES, free.q[0])
            for kind in (RoboturbIK, PythonIK))
    ik = RoboturbIK(settings=six_d(execution_margin=5e-4), scene=scene)
    held = a.active[:, 0] >= 0
    assert held.mean() > 0.05 and a.switches == b.switches
    radius = np.array(ik.radii)
    D = np.array([band.distance(ik.monitored_points(q)) - radius for q in a.q])
    kept = scene.distmin + settings.execution_margin          # the IK's distance kept
    assert ik.settings.distmin == pytest.approx(kept, abs=1e-15)
    assert D.min() >= kept - 1e-9
    on_band = D[held, a.active[held, 0]] - kept              # smooth: held at d + W >= 0
    assert (np.abs(on_band).max() if not smooth else abs(on_band.min())) < 1e-9
    for name in ('q', 'distances', 'active', 'q_free_step'):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-12, rtol=0,
                                   err_msg=name)


_AFTER_LOAD = '''
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from serpentine import plane_for_bead, serpentine_poses
from roboturb_ik import collision_kernel as c, decision_state as d, network_kernel as n
from roboturb_ik import roboturb_kernel as k
from roboturb_ik.roboturb import RoboturbIK, SolverSettings, load_compiled
load_compiled()
kernels = [k.free_run, k.wall_run, k.lookahead_run, d.save, d.restore, c.set_collision,
           c.self_motion, c.is_fixed, n.serial_body_poses, c.distances]
before = [len(f.signatures) for f in kernels]
ik = RoboturbIK()
q0 = np.array(ik.model.data['initial'])
poses, t, bead = serpentine_poses(ik.tool_pose(q0), beads=4, length=0.03)
free = ik.solve(poses, t, q0)
elbow = np.array([ik.elbow_point(q) for q in free.q])
plane = plane_for_bead(elbow, bead, 2, [-1.0, 0.0, 0.0], ik.settings.distmin)
held = 0
for smooth in (True, False):
    r = RoboturbIK(plane=plane, settings=SolverSettings(smooth_activation=smooth)).solve(
        poses, t, free.q[0])
    held += int((r.active[:, 0] >= 0).sum())
print(held, before == [len(f.signatures) for f in kernels], min(before))
'''


def test_load_compiled_leaves_nothing_to_compile_at_the_first_solve():
    """The node's start-up (load_compiled) loads every kernel a solve calls from Python for
    the argument types a solve passes it: a fresh process's solves afterwards (free, a plane
    with both activation laws) add no specialization."""
    import subprocess
    import sys
    out = subprocess.run([sys.executable, '-c', _AFTER_LOAD, str(Path(__file__).parent)],
                         capture_output=True, text=True, timeout=600, check=True).stdout.split()
    held, same, loaded = int(out[0]), out[1] == 'True', int(out[2])
    assert held > 10 and loaded >= 1             # the wall runs ran; every kernel was loaded
    assert same


def _three_circuits(q7: np.ndarray):
    """The Roboturb with two chains beside the trajectory chain, closed at q7: the carriage on
    the rail (its p_y primary, eq. 7.1) and a collision chain from a wall to the elbow that
    only watches (all six joints secondary: its p_z follows the elbow's distance). Returns the
    compiled network (Net), its state q (25,), the generic network and its partition.

    (With the torch free about its axis instead, N_s is singular here: the Roboturb's torch
    axis passes through the wrist centre, so its roll cannot move the elbow.)
    """
    from roboturb_ik.chains import p3r3
    from roboturb_ik.network import KinematicNetwork
    m = IK.model
    B = IK.robot.body_poses(q7)
    T_tb = np.eye(4)
    T_tb[:3, :3] = IK.tool_pose(Q0)[:3, :3]
    T_elbow = B[IK.elbow_body] @ IK.T_elbow
    T_wall = np.empty((4, 4))
    collision_kernel.plane_frame(T_elbow[:3, 3] + np.array([0.05, 0.0, 0.0]),
                                 np.array([-1.0, 0.0, 0.0]), np.ascontiguousarray(T_elbow),
                                 T_wall)
    carriage = IK.carriage_body
    q = np.concatenate([q7, close_3p3r(T_tb, IK.tool_pose(q7)),
                        close_3p3r(np.eye(4), B[carriage]), close_3p3r(T_wall, T_elbow)])
    net = network_kernel.new_net(np.stack([T_tb, np.eye(4), T_wall]),
                              np.array([7, carriage, IK.elbow_body], dtype=np.int64),
                              np.stack([m.T_tool, np.eye(4), IK.T_elbow]),
                              np.array([7, 8, 9, 10, 11, 12, 14], dtype=np.int64),
                              np.array([i for i in range(25)
                                        if i not in (7, 8, 9, 10, 11, 12, 14)], dtype=np.int64))
    joints = (m.joints + p3r3('traj_', m.root, m.tool_parent, T_tb)[0]
              + p3r3('cart_', m.root, m.joints[0].child, np.eye(4))[0]
              + p3r3('coll_', m.root, m.elbow_body, T_wall)[0])
    ref = KinematicNetwork(joints, m.root, q, cuts=['traj_rz', 'cart_rz', 'coll_rz'])
    part = Partition(ref, [f'traj_{j}' for j in ('px', 'py', 'pz', 'rx', 'ry', 'rz')]
                     + ['cart_py'])
    return net, q, ref, part, T_wall


def test_a_three_circuit_network_steps_through_the_same_compiled_code():
    """Three circuits (trajectory, carriage, a watching collision chain) through the solver's
    compiled evaluation and Algorithm 2: N, q_e, N_e against the generic KinematicNetwork,
    then one primary displacement integrated to closure by both, to 1e-12; the watching
    chain's p_z is then the elbow's distance to its wall by forward kinematics."""
    from roboturb_ik.closure import ClosureSettings, integrate_step
    rng = np.random.default_rng(17)
    q7 = Q0 + rng.normal(scale=0.2, size=7)
    net, q_closed, ref, part, T_wall = _three_circuits(q7)
    assert list(part.p) == list(net.prim) and list(part.s) == list(net.sec)
    assert ref.cuts == [7 + 6 * c - 1 for c in range(1, 4)]      # each chain's rz closes one
    for _ in range(5):
        q = q_closed + rng.normal(scale=1e-3, size=25)            # open every circuit a little
        ev = ref.evaluate(q)
        N, qe, Ne, B = np.empty((18, 25)), np.empty(18), np.empty((18, 18)), np.empty((8, 4, 4))
        network_kernel.evaluate(q, IK._robot, net, N, qe, Ne, B)
        np.testing.assert_allclose(N, ev.N, atol=1e-13)
        np.testing.assert_allclose(qe, ev.qe.reshape(-1), atol=1e-13)
        np.testing.assert_allclose(Ne, ev.Ne, atol=1e-13)
    step = network_kernel.Step(1.0, 1e-12, 20, np.array([0.0, 1.0, 0.0]), 0.0, 0.0)
    dq_p = np.array([0.004, -0.003, 0.002, 0.01, -0.02, 0.001, -0.002])
    q = q_closed.copy()
    Ns, B = np.empty((18, 18)), np.empty((8, 4, 4))
    status, it, pos, rot = network_kernel.integrate(q, dq_p, IK._robot, net, step, Ns, B)
    q_ref, ev, it_ref = integrate_step(ref, part, q_closed, dq_p, ref.evaluate(q_closed),
                                       ClosureSettings(ke_dt=1.0, tol=1e-12, max_iter=20))
    assert status == network_kernel.OK and it == it_ref and max(pos, rot) <= 1e-12
    np.testing.assert_allclose(q, q_ref, atol=1e-12)
    np.testing.assert_allclose(Ns, ev.N[:, part.s], atol=1e-12)
    np.testing.assert_allclose(q[net.prim] - q_closed[net.prim], dq_p, atol=1e-15)
    elbow = (IK.robot.body_poses(q[:7])[IK.elbow_body] @ IK.T_elbow)[:3, 3]
    distance = (elbow - T_wall[:3, 3]) @ T_wall[:3, 2]
    assert abs(q[21] - q_closed[21]) > 1e-4                   # the elbow moved off the wall
    assert abs(q[21] - distance) < 1e-12


def test_the_torch_roll_is_joint_7_alone():
    """With the tip and the torch axis fixed (the 5-D task) the self-motions are two: the
    rail's (eq. 7.1's redundancy) and joint 7 alone; by finite differences of the FK."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = Q0 + rng.normal(scale=0.2, size=7)
        h = 1e-5
        J = np.empty((6, 7))
        for j in range(7):                            # central differences: error ~ h^2
            Tp, Tm = (IK.tool_pose(q + d * np.eye(7)[j]) for d in (h, -h))
            J[:, j] = np.r_[Tp[:3, 3] - Tm[:3, 3], Tp[:3, 2] - Tm[:3, 2]] / (2 * h)
        _, s, vt = np.linalg.svd(J)
        assert s[4] > 1e-2 and s[5] < 1e-9            # rank 5: two redundant degrees
        null = vt[5:].T                               # (7, 2)
        e7 = np.eye(7)[6]
        np.testing.assert_allclose(null @ (null.T @ e7), e7, atol=1e-6)   # e7 in the null space


@pytest.fixture(scope='module')
def axis_free():
    """The serpentine path with the torch axis free (5-D task), free mode and a band."""
    ik = RoboturbIK(settings=SolverSettings(torch_axis_free=True))
    return ik, ik.solve(POSES, TIMES, Q0)


def test_the_torch_axis_free_holds_joint_7_and_keeps_the_tip_and_the_axis(free, axis_free):
    ik, r = axis_free
    assert r.max_closure <= 1e-9
    assert np.ptp(r.q[:, 6]) == 0.0 and r.q[0, 6] == Q0[6]     # joint 7 held from the start
    roll = []
    for i in range(0, len(POSES), 3):
        T = urdf_fk(urdf_path(), r.q[i])
        assert np.linalg.norm(T[:3, 3] - POSES[i][:3, 3]) <= 1e-9
        assert np.linalg.norm(np.cross(T[:3, 2], POSES[i][:3, 2])) <= 1e-9
        roll.append(np.arctan2(np.cross(POSES[i][:3, 0], T[:3, 0]) @ T[:3, 2],
                               POSES[i][:3, 0] @ T[:3, 0]))
    # the 6-D task's joints 1-6 unchanged; its joint 7 is this one turned back by the roll
    np.testing.assert_allclose(r.q[:, :6], free.q[:, :6], atol=1e-8)
    np.testing.assert_allclose(r.q[::3, 6] + np.array(roll), free.q[::3, 6], atol=1e-8)
    assert np.ptp(free.q[:, 6]) > 0.05                       # the 6-D task rolls joint 7


def test_with_the_torch_axis_free_the_band_still_holds_the_arm(free):
    """Smooth activation on a band with the 5-D task: every watched point at least Distmin,
    the compiled decision equal to the Python oracle."""
    from python_decision import PythonIK
    for smooth in (False, True):
        r, o = (kind(scene=_band_scene(free), settings=SolverSettings(
            smooth_activation=smooth, torch_axis_free=True)).solve(POSES, TIMES, free.q[0])
            for kind in (RoboturbIK, PythonIK))
        assert (r.mode == MODE_COLLISION).any() and r.switches == o.switches
        assert r.distances.min() >= _band_scene(free).distmin - 1e-9
        assert np.ptp(r.q[:, 6]) == 0.0
        np.testing.assert_allclose(r.q, o.q, atol=1e-12, rtol=0)


@pytest.mark.parametrize('closure, said', [(2.5e-4, 'closure 2.500e-04'),
                                           (4.8e16, 'the closure diverged')])
def test_a_failed_step_says_its_closure_or_that_it_diverged(closure, said):
    """A collision-mode step that hits the iteration cap names its closure error, or, past a
    metre, says the iteration ran away (a figure of 1e16 m means nothing to a user)."""
    from roboturb_ik import decision_state as ds
    from roboturb_ik import network_kernel
    from roboturb_ik.faults import fault_error
    log = ds.new_log(4)
    log.fault[ds.F_STATUS], log.fault[ds.F_IT] = network_kernel.CAP, 14
    log.fault[ds.F_POS], log.fault[ds.F_ROT] = closure, 0.0
    e = fault_error(ds.HELD_FAILED, log, (2618, 0), lambda pair: 'wrist_1 / wall band', 0.03)
    assert f'iteration cap reached after 14 iterations ({said}, collision mode, wrist_1' in str(e)


def test_a_step_that_fails_near_a_singular_posture_says_so_and_names_the_joints():
    """The torch raised straight up (pointing down) bends the elbow until Algorithm 2 cannot
    close a step: the error adds N_s's condition number over the points before (as the solver
    reports them for the path cut there) and the joints of its weakest direction, the elbow's
    first."""
    import re
    T0 = IK.tool_pose(Q0)
    s = np.arange(0.0, 0.8, 0.002)
    poses = np.repeat(T0[None], len(s), axis=0)
    poses[:, 2, 3] += s
    t = 0.1 * np.arange(1, len(s) + 1)
    with pytest.raises(IKError) as failed:
        IK.solve(poses, t, Q0, layer=2)
    e = failed.value
    said = re.search(r"N_s's condition number over the 5 points before ([\d., e+]+), its "
                     r'weakest direction mostly (joint_\d) ', str(e))
    assert e.layer == 2 and 'iteration cap reached' in e.reason and said, str(e)
    cut = IK.solve(poses[:e.point], t[:e.point], Q0)
    assert said.group(1).rstrip(', ') == ', '.join(f'{c:.3g}' for c in cut.cond[-5:])
    assert np.all(np.diff(cut.cond[-5:]) > 0) and cut.cond[-1] > 1.5 * cut.cond[-5]
    assert said.group(2) == 'joint_4'


def test_a_plan_field_of_times_reaches_the_compiled_runs_contiguous():
    """A plan's field (plan['t']) is a strided view; the compiled runs were compiled (the
    warm-up) for C arrays, and a strided one would compile them again inside a solve."""
    from roboturb_ik.path_checks import checked_inputs
    plan = np.zeros(5, dtype=[('x', float), ('t', float)])
    plan['t'] = np.arange(5.0)
    assert not plan['t'].flags.c_contiguous
    targets, t, _ = checked_inputs(np.tile(np.eye(4), (5, 1, 1)), plan['t'], np.zeros(7), None)
    assert t.flags.c_contiguous and targets.flags.c_contiguous
    np.testing.assert_array_equal(t, np.arange(5.0))
