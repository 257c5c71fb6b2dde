"""The torch's roll as a second redundant degree (issue 25; seed 001, eq. 4.22 in a third
circuit): with the torch free about an axis off the wrist centre (a gooseneck torch) the
Roboturb has two redundant degrees; where two walls press the elbow at once circuit 3 holds the
second beside the first, and a wall at the wrist centre, which the rail's self-motion cannot
move, is held by the roll.
"""

import functools

import numpy as np
import pytest
from serpentine import serpentine_poses

from roboturb_description.model import gooseneck_torch, initial_configuration, roboturb_model
from roboturb_description.scene import Mesh, MonitoredPoint, Plane, Scene
from roboturb_description.urdf import urdf_forward_kinematics, urdf_from_model
from roboturb_ik.roboturb import IKError, RoboturbIK, SolverSettings
from roboturb_ik.solver_state import MODE_ROLL, MODE_TWO_PAIRS

BENT = gooseneck_torch()
STRAIGHT, NECK, BEND = 0.20, 0.12, np.radians(30.0)        # gooseneck_torch's defaults
ELBOW = MonitoredPoint('elbow', 'arm', np.array([0.15, 0.0, 0.0]))
WRIST = MonitoredPoint('wrist_centre', 'wrist_1', np.zeros(3))


def test_the_torch_axis_offset_says_which_torch_gives_a_second_redundant_degree():
    """The straight torch's axis is joint 7's, through the wrist centre (the last three axes
    meet at wrist_3's origin): 0. The gooseneck's axis passes through the bend point (0, 0,
    -0.2) of wrist_3 along the bent neck: |b x a| = 0.2 sin 30 deg = 0.1 m. Only the bent
    torch with its axis free can hold two pairs.
    """
    straight = RoboturbIK(roboturb_model())
    assert straight.torch_axis_offset() == pytest.approx(0.0, abs=1e-12)
    assert not straight.two_pairs
    bent = RoboturbIK(BENT)
    assert bent.torch_axis_offset() == pytest.approx(STRAIGHT * np.sin(BEND), abs=1e-12)
    assert bent.two_pairs
    assert not RoboturbIK(BENT, SolverSettings(torch_axis_free=False)).two_pairs
    np.testing.assert_allclose(BENT.T_tool[:3, 3],
                               [NECK * np.sin(BEND), 0.0, -STRAIGHT - NECK * np.cos(BEND)],
                               atol=1e-12)


@functools.lru_cache(maxsize=3)
def _path(turn: float = np.pi):
    """The serpentine from the bent torch's start (joint 7 turned by ``turn`` from the
    initial posture), its start and its free-mode elbow and wrist centre (N, 3) each."""
    q0 = np.array(initial_configuration(BENT))
    q0[6] += turn
    ik = RoboturbIK(BENT, scene=Scene(0.03, [Plane('far', (0.0, -5.0, 0.0), (0.0, 1.0, 0.0))],
                                      [ELBOW, WRIST]))
    poses, times, _ = serpentine_poses(ik.tool_pose(q0))
    free = ik.solve(poses, times, q0)
    points = np.array([ik.monitored_points(q) for q in free.q])
    return poses, times, q0, points[:, 0], points[:, 1]


def _corner(depth: float = 0.02) -> Scene:
    """Two planes across each other, each ``depth`` m inside Distmin of the free elbow's
    farthest reach towards it (as test_roboturb's two-wall refusal)."""
    elbow = _path()[3]
    y = elbow[:, 1].min() + depth - 0.03
    x = elbow[:, 0].min() + depth - 0.03
    return Scene(0.03, [Plane('band', (0.0, y, 0.0), (0.0, 1.0, 0.0)),
                        Plane('blade_b', (x, 0.0, 0.0), (1.0, 0.0, 0.0))], [ELBOW])


def test_two_walls_the_6d_task_refuses_are_held_at_once_with_the_torch_axis_free():
    """The 6-D task cannot hold the elbow at both planes (one redundant degree); with the
    axis free the same path solves, the elbow at Distmin from both planes where both are held
    (their distance by the plane's equation: an analytic reference), every distance at least
    Distmin, the torch tip and axis on the path by the URDF's FK (an independent one)."""
    scene = _corner()
    ik, r, poses = _refused_then_solved(np.pi, scene, 'both need the collision chain')
    two = np.flatnonzero(r.mode == MODE_TWO_PAIRS)
    assert two.size >= 1
    assert {tuple(p) for p in r.active[two]} | {tuple(p) for p in r.active2[two]} == {(0, 0),
                                                                                      (0, 1)}
    kept = ik.settings.distmin
    for plane in scene.planes:
        n = np.asarray(plane.normal, float)
        d = np.array([n @ (ik.elbow_point(q) - plane.point) for q in r.q])
        assert d.min() >= kept - 1e-9, plane.name
        np.testing.assert_allclose(d[two], kept, atol=1e-9, err_msg=plane.name)
    _on_the_path(r, poses)
    assert r.max_closure <= 1e-9
    assert np.all(r.cond[two] < ik.settings.cond_max) and np.isfinite(r.cond).all()


def _elbow_and_wrist() -> Scene:
    """At the serpentine's start from the initial posture: a plane under the elbow 1 cm inside
    Distmin (normal +y) and a plate beside the wrist centre 0.5 cm inside it (normal (-0.6,
    0.8, 0): the elbow well clear of it)."""
    _, _, _, elbow, wrist = _path(0.0)
    n = np.array([-0.6, 0.8, 0.0])
    return Scene(0.03, [Plane('band', elbow[0] - 0.021 * np.array([0.0, 1.0, 0.0]),
                              (0.0, 1.0, 0.0)),
                        Plane('plate', wrist[0] - 0.026 * n, n)], [ELBOW, WRIST])


def test_walls_pressing_the_elbow_and_the_wrist_are_held_at_once_with_the_torch_axis_free():
    """The 6-D task cannot hold the wrist centre (fixed by the torch pose); with the axis free
    the rail's and the roll's self-motions hold the elbow at one plane and the wrist at the
    other at once, both at Distmin by the planes' equations, the tip and the axis on the
    path."""
    scene = _elbow_and_wrist()
    ik, r, poses = _refused_then_solved(0.0, scene,
                                        "wrist_centre / wall 'plate'.*cannot hold it there")
    two = np.flatnonzero(r.mode == MODE_TWO_PAIRS)
    held = {(tuple(r.active[i]), tuple(r.active2[i])) for i in two}
    assert ((0, 0), (1, 1)) in held and two.size >= 10     # elbow / band, wrist / plate
    kept = ik.settings.distmin
    points = np.array([ik.monitored_points(q) for q in r.q])           # (N, P, 3) by FK
    normals = np.array([plane.normal for plane in scene.planes], float)
    d = np.einsum('npk,wk->npw', points, normals) - np.einsum(
        'wk,wk->w', normals, [plane.point for plane in scene.planes])
    assert d.min() >= kept - 1e-9
    for i in two:
        for p, w in (r.active[i], r.active2[i]):
            assert d[i, p, w] == pytest.approx(kept, abs=1e-9), (i, p, w)
    _on_the_path(r, poses)


def test_the_two_pair_branch_is_the_python_oracle():
    """The compiled branch (two_pairs_kernel) decides as the oracle (test/python_decision.py)
    written over the same primitives: the same modes, pairs and switches, the joints and
    distances to 1e-12 (as test_roboturb's other axis-free comparison: the torch free about
    its axis, the compiled step's sums are not the oracle's to the bit)."""
    from python_decision import PythonIK
    for turn, scene, mode in ((np.pi, _corner(), MODE_TWO_PAIRS),
                              (np.pi / 2, _cover(), MODE_ROLL),
                              (0.0, _elbow_and_wrist(), MODE_TWO_PAIRS)):
        poses, times, q0, _, _ = _path(turn)
        a, b = (kind(BENT, scene=scene).solve(poses, times, q0)
                for kind in (RoboturbIK, PythonIK))
        _same(a, b, mode)


def _same(a, b, mode):
    """a (compiled) and b (oracle) decided alike, ``mode`` among the points."""
    assert (a.mode == mode).any()
    assert a.switches == b.switches
    for name in ('mode', 'active', 'active2'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ('q', 'distances', 'free_distance'):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-12, rtol=0,
                                   err_msg=name)


def _cover() -> Scene:
    """A plane over the wrist centre, 2 cm inside Distmin of its highest point along the
    serpentine started with the neck turned by pi/2, the wrist centre alone watched (the
    elbow is higher: a plate over the wrist)."""
    wrist = _path(np.pi / 2)[4]
    return Scene(0.03, [Plane('cover', (0.0, 0.0, wrist[:, 2].max() + 0.02), (0.0, 0.0, -1.0))],
                 [WRIST])


def test_a_wall_at_the_wrist_the_6d_task_cannot_hold_is_held_by_the_torch_roll():
    """The wrist centre is fixed by the 6-D torch pose (the rail's self-motion does not move
    it: the 6-D task refuses, naming it); with the axis free the roll moves it, and the wrist
    is held at Distmin from the plane (by the plane's equation) while the rail follows the tool
    (circuit 2 the carriage chain), the tip and the axis on the path by the URDF's FK."""
    scene = _cover()
    ik, r, poses = _refused_then_solved(np.pi / 2, scene,
                                        "wrist_centre / wall 'cover'.*cannot hold it there")
    roll = np.flatnonzero(r.mode == MODE_ROLL)
    assert roll.size >= 20 and set(map(tuple, r.active[roll])) == {(0, 0)}
    kept = ik.settings.distmin
    z = scene.planes[0].point[2]
    d = np.array([z - ik.monitored_points(q)[0, 2] for q in r.q])
    assert d.min() >= kept - 1e-9
    np.testing.assert_allclose(d[roll], kept, atol=1e-9)
    assert r.distances.min() >= kept - 1e-9
    _on_the_path(r, poses)
    assert any(said == "collision wrist_centre / wall 'cover', held by the torch roll"
               for _, said in r.switches)
    assert np.ptp(r.q[roll, 6]) > 0.01             # joint 7 moves: the roll holds it


def _patch(centre: np.ndarray, half: float = 0.02) -> Mesh:
    """A horizontal square of side 2 ``half`` m centred at ``centre``, facing up (two
    triangles)."""
    corners = [centre + half * np.array([a, b, 0.0]) for a, b in ((-1, -1), (1, -1), (1, 1),
                                                                  (-1, 1))]
    return Mesh('patch', 'patch', np.array(corners), np.array([[0, 1, 2], [0, 2, 3]]))


def test_a_third_pair_inside_distmin_with_two_held_is_refused_alike_by_kernel_and_oracle():
    """The elbow between the band and the plate, the wrist centre over a square patch 2 cm
    under its free path at point 298: two pairs are held (the torch's roll and the rail), a
    third comes inside Distmin at point 300 and the layer is refused there (THIRD_PAIR,
    two_pairs_kernel.both_pairs), by the compiled decision and the oracle alike. Up to the
    refused point the path solves, the two held pairs at Distmin by the band's plane equation
    and the square's own distance (an independent reference: the offset from its edges)."""
    from python_decision import PythonIK
    poses, times, q0, _, wrist = _path(0.0)
    centre, half = wrist[298] - np.array([0.0, 0.0, 0.02]), 0.02
    base = _elbow_and_wrist()
    scene = Scene(base.distmin, base.planes, [ELBOW, WRIST], meshes=[_patch(centre, half)])
    ik = RoboturbIK(BENT, scene=scene)
    refusals = []
    for solver in (ik, PythonIK(BENT, scene=scene)):
        with pytest.raises(IKError, match='with two other pairs held at Distmin') as e:
            solver.solve(poses, times, q0)
        refusals.append(str(e.value))
    assert refusals[0] == refusals[1] and e.value.point == 300
    kept = ik.settings.distmin
    assert float(e.value.reason.split(': ')[1].split(' m')[0]) < kept
    r = ik.solve(poses[:e.value.point], times[:e.value.point], q0)
    assert r.mode[-1] == MODE_TWO_PAIRS
    assert {tuple(r.active[-1]), tuple(r.active2[-1])} == {(0, 0), (1, 2)}
    elbow, wrist_c = ik.monitored_points(r.q[-1])
    band = scene.planes[0]
    assert np.asarray(band.normal, float) @ (elbow - band.point) == pytest.approx(kept, abs=1e-9)
    off = np.abs(wrist_c - centre)
    assert np.linalg.norm([max(off[0] - half, 0.0), max(off[1] - half, 0.0), off[2]]) == \
        pytest.approx(kept, abs=1e-9)


@functools.lru_cache(maxsize=1)
def _urdf() -> str:
    """The bent torch's URDF (its FK: the independent reference)."""
    return urdf_from_model(BENT)


def _refused_then_solved(turn: float, scene: Scene, refusal: str):
    """The serpentine started with the neck turned by ``turn``: the 6-D task refuses it with
    ``refusal`` (a regex); with the axis free it solves: (the solver, its result, the poses)."""
    poses, times, q0, _, _ = _path(turn)
    with pytest.raises(IKError, match=refusal):
        RoboturbIK(BENT, SolverSettings(torch_axis_free=False), scene=scene).solve(
            poses, times, q0)
    ik = RoboturbIK(BENT, scene=scene)
    return ik, ik.solve(poses, times, q0), poses


def _on_the_path(r, poses) -> None:
    """The torch tip on the poses to 1e-9 m and its axis to 1e-9 rad by the URDF's FK."""
    T = np.array([urdf_forward_kinematics(_urdf(), q) for q in r.q])
    np.testing.assert_allclose(T[:, :3, 3], poses[:, :3, 3], atol=1e-9)
    assert np.linalg.norm(np.cross(T[:, :3, 2], poses[:, :3, 2]), axis=1).max() <= 1e-9
