"""The arm's link volumes against the cell, checked by coal on what the IK solves (issue: the
real cell's geometry; ARCHITECTURE.md scene v3): the capsules the scene names against the
monitored points alone.
"""

import dataclasses

import numpy as np
import pytest
from test_walls import Q0, layer

from roboturb_bringup.link_clearance import coal_link_clearances, own_link_clearances
from roboturb_description.distance import clearance
from roboturb_description.model import roboturb_model
from roboturb_description.scene import load_scene
from roboturb_description.volumes import arm_volumes, capsule_segments
from roboturb_ik.roboturb import RoboturbIK

coal = pytest.importorskip('coal')
stl = pytest.importorskip('stl')


def _solve(links, k):
    """Layer k of the default plan solved in the default scene with those link volumes."""
    rows, poses = layer(k)
    scene = dataclasses.replace(load_scene(None), links=links)
    ik = RoboturbIK(scene=scene)
    return scene, ik, ik.solve(poses, rows['t'], Q0, layer=k)


@pytest.fixture(scope='module')
def solved():
    """Layer 1 with the three monitored points only (no link volumes)."""
    _, ik, r = _solve([], 1)
    return ik, r


@pytest.mark.parametrize('k', [1, 0])
def test_the_capsules_keep_distmin_where_the_points_alone_do_not(k):
    """Layer 1 and the contour in the default scene (the band a cylinder, the next blade a
    mesh). With its link volumes (each capsule watched at its point nearest each wall, sliding
    along it) every capsule it names keeps Distmin from both walls by coal; the held ones touch
    what the IK keeps (Distmin plus its execution margin) to 1e-9 m. With the monitored points
    alone the elbow is held there and the 40 mm arm and forearm tubes come 20 mm nearer. coal
    and roboturb_description.distance agree on every sample to 1e-9 m (signed: the carriage
    rides the rail through the band).
    """
    model = roboturb_model()
    caps = arm_volumes(model)
    names = [c.name for c in caps]
    scene, ik, with_volumes = _solve(load_scene(None).links, k)
    assert scene.slides
    kept = ik.settings.distmin
    assert set(scene.links) >= {'arm', 'forearm', 'wrist_1', 'torch'}
    theirs = coal_link_clearances(model, caps, scene, with_volumes.q)
    np.testing.assert_allclose(own_link_clearances(model, caps, scene, with_volumes.q), theirs,
                               atol=1e-9)
    for link in scene.links:
        assert theirs[:, names.index(link)].min() >= scene.distmin - 1e-9, link
    for link in ('arm', 'forearm'):
        assert theirs[:, names.index(link)].min() == pytest.approx(kept, abs=1e-9)
    _, _, points_only = _solve([], k)
    theirs = coal_link_clearances(model, caps, scene, points_only.q)
    for link in ('arm', 'forearm'):
        radius = caps[names.index(link)].radius
        assert theirs[:, names.index(link)].min() == pytest.approx(kept - radius, abs=1e-9)


@pytest.mark.parametrize('case', ['two walls', 'the roll'])
def test_a_bent_torch_holds_two_walls_at_once_and_the_wrist_by_its_roll(case):
    """Issue 25's cases in the default channel, a gooseneck torch (model.gooseneck_torch, its
    axis 0.1 m off the wrist centre) free about its axis. 'two walls': the neck turned by
    joint 7 + pi/2 over layer 1, where the band and the next blade both press the upper arm
    circuit 3 holds the second wall beside the first (with one pair at a time the layer
    stopped at point 211). 'the roll': turned by -pi/2 over the contour, wrist_1 at the band,
    which the rail's self-motion does not move, is held by the roll (the layer stopped at
    point 361). By coal: the held capsule at what the IK keeps from the held walls at those
    points, every capsule the scene watches at Distmin or more; the torch tip and axis on the
    plan by the URDF's FK.
    """
    from roboturb_description.model import gooseneck_torch, initial_configuration
    from roboturb_description.urdf import urdf_forward_kinematics, urdf_from_model
    from roboturb_ik.solver_state import MODE_ROLL, MODE_TWO_PAIRS
    turn, k, n, mode, link, walls = {
        'two walls': (np.pi / 2, 1, 400, MODE_TWO_PAIRS, 'arm', [0, 1]),  # stops at 867
        'the roll': (-np.pi / 2, 0, None, MODE_ROLL, 'wrist_1', [0])}[case]
    bent = gooseneck_torch()
    q0 = np.array(initial_configuration(bent))
    q0[6] += turn
    scene = load_scene(None)
    scene = dataclasses.replace(scene, links=[*scene.links, 'torch_neck'])
    rows, poses = layer(k)
    rows, poses = rows[:n], poses[:n]
    ik = RoboturbIK(bent, scene=scene)
    r = ik.solve(poses, rows['t'], q0, layer=k)
    held = np.flatnonzero(r.mode == mode)
    assert held.size >= 10
    caps = arm_volumes(bent)
    names = [c.name for c in caps]
    theirs = coal_link_clearances(bent, caps, scene, r.q)
    np.testing.assert_allclose(own_link_clearances(bent, caps, scene, r.q), theirs, atol=1e-9)
    for watched in scene.links:
        assert theirs[:, names.index(watched)].min() >= scene.distmin - 1e-9, watched
    # what the IK holds: Distmin with two walls, smooth activation's d + W by the roll
    own = r.distances[held, r.active[held, 0], r.active[held, 1]]
    np.testing.assert_allclose(theirs[held, names.index(link), walls[0]], own, atol=1e-9)
    if mode == MODE_TWO_PAIRS:
        np.testing.assert_allclose(theirs[held][:, names.index(link), walls],
                                   ik.settings.distmin, atol=1e-9)
    urdf = urdf_from_model(bent)
    T = urdf_forward_kinematics(urdf, r.q)
    np.testing.assert_allclose(T[:, :3, 3], poses[:, :3, 3], atol=1e-9)
    assert np.linalg.norm(np.cross(T[:, :3, 2], poses[:, :3, 2]), axis=1).max() <= 1e-9


def cube(centre, half):
    """A closed cube's 12 triangles (12, 3, 3), wound so the normals point out."""
    c = np.array(centre, dtype=float)
    V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    V = c + half * V
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    T = V[F]
    n = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    assert np.all(np.sum(n * (T.mean(axis=1) - c), axis=1) > 0)
    return T


def test_a_bracket_across_the_forearm_passes_the_points_and_coal_sees_the_body_cross(
        solved, tmp_path):
    """A 40 mm cube (a bracket, an STL written with numpy-stl, read through a v3 scene) where
    the forearm's middle is at the layer's first point: the three monitored points keep more
    than Distmin from it over the whole layer, so the point model would pass; coal finds the
    forearm's capsule through it (in collision, distance <= 0) at that point.
    """
    from stl import mesh as stl_mesh
    ik, r = solved
    model = roboturb_model()
    caps = arm_volumes(model)
    forearm = [c.name for c in caps].index('forearm')
    A, B = capsule_segments(model, caps, r.q[:1])
    middle = 0.5 * (A[0, forearm] + B[0, forearm])
    m = stl_mesh.Mesh(np.zeros(12, dtype=stl_mesh.Mesh.dtype))
    m.vectors[:] = cube(middle, 0.02)
    m.save(str(tmp_path / 'bracket.stl'))
    (tmp_path / 'scene.yaml').write_text('meshes:\n  - {name: bracket, file: bracket.stl}\n')
    scene = load_scene(tmp_path / 'scene.yaml')
    (bracket,) = scene.meshes
    P = np.array([ik.monitored_points(q) for q in r.q]).reshape(-1, 3)
    points = clearance(P, P, 0.0, bracket).distance
    assert points.min() > scene.distmin
    theirs = coal_link_clearances(model, caps, scene, r.q[:1])
    assert theirs[0, forearm, 0] <= 0.0
    shape = coal.BVHModelOBBRSS()
    shape.beginModel(12, 8)
    shape.addVertices(bracket.vertices)
    shape.addTriangles(bracket.faces)
    shape.endModel()
    from roboturb_bringup.link_clearance import _coal_capsule_frames
    R, c = _coal_capsule_frames(A[:1, forearm], B[:1, forearm])
    result = coal.CollisionResult()
    coal.collide(coal.Capsule(caps[forearm].radius, caps[forearm].length),
                 coal.Transform3s(R[0], c[0]), shape, coal.Transform3s(),
                 coal.CollisionRequest(), result)
    assert result.isCollision()


def test_the_6d_counterpart_of_a_torch_axis_free_solve_is_the_6d_solve():
    """Layer 1 of the default plan in the default scene, solved with the torch axis free and
    with the 6-D task: the report's 6-D postures (joint 7 turned back by the roll) are the 6-D
    solve's to 1e-8, joint 7 is held, and coal finds the same smallest link clearance in both
    (the torch is on joint 7's axis: the freed roll moves no volume)."""
    from roboturb_bringup.torch_axis import six_d_postures, torch_axis_summary, torch_roll
    from roboturb_ik.solver_types import SolverSettings
    rows, poses = layer(1)
    scene = load_scene(None)
    solved = {free: RoboturbIK(scene=scene, settings=SolverSettings(torch_axis_free=free))
              .solve(poses, rows['t'], Q0, layer=1) for free in (True, False)}
    ik = RoboturbIK(scene=scene)
    Q = solved[True].q
    assert np.ptp(Q[:, 6]) == 0.0
    tool = np.array([ik.tool_pose(q) for q in Q])
    roll = torch_roll(tool, rows)
    assert np.ptp(roll) > 0.1
    np.testing.assert_allclose(six_d_postures(Q, roll), solved[False].q, atol=1e-8)
    s = torch_axis_summary(ik.model, scene, {'layer_1': tool}, {'layer_1': rows},
                           {'layer_1': Q}, True)['layer_1']
    assert s['clearance_gain_m'] == pytest.approx(0.0, abs=1e-9)
    assert s['min_link_clearance_m'] == pytest.approx(ik.settings.distmin, abs=1e-9)
    assert s['joint_7_travel_6d_rad'] == pytest.approx(
        np.abs(np.diff(solved[False].q[:, 6])).sum(), rel=1e-6)


# --- a post and a mesh across the forearm's middle: the capsule slides, its ends do not -------

def _serpentine():
    """The IK tests' serpentine path (the torch's poses, times) from the model's initial
    posture, and its free-mode solution."""
    from serpentine import serpentine_poses
    ik = RoboturbIK()
    poses, times, _ = serpentine_poses(ik.tool_pose(Q0))
    return poses, times, ik.solve(poses, times, Q0)


@pytest.fixture(scope='module')
def serpentine():
    return _serpentine()


def _across_the_forearm(free_q, gap):
    """(centre (3,), axis (3,)) of a vertical line ``gap`` ahead of the forearm's middle where
    the free solution's forearm reaches farthest along the rail, across it in plan view."""
    model = roboturb_model()
    cap = next(c for c in arm_volumes(model) if c.name == 'forearm')
    A, B = (x[:, 0] for x in capsule_segments(model, [cap], free_q))
    i = int(np.argmax((A + B)[:, 1]))
    d = (B[i] - A[i])[:2]
    normal = np.array([-d[1], d[0]]) / np.linalg.norm(d)
    centre = 0.5 * (A[i] + B[i])
    centre[:2] += gap * normal
    return centre, np.array([0.0, 0.0, 1.0])


def _tube(tmp_path, centre, radius, sides=48, z=(-0.1, 0.3)):
    """A vertical open tube of triangles about ``centre`` (normals out), written as a binary
    STL with numpy-stl and read back through a v3 scene file: the Mesh."""
    from stl import mesh as stl_mesh
    phi = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    ring = np.column_stack([centre[0] + radius * np.cos(phi), centre[1] + radius * np.sin(phi)])
    lo = np.column_stack([ring, np.full(sides, z[0])])
    hi = np.column_stack([ring, np.full(sides, z[1])])
    tris = []
    for k in range(sides):
        j = (k + 1) % sides
        tris += [[lo[k], lo[j], hi[j]], [lo[k], hi[j], hi[k]]]
    m = stl_mesh.Mesh(np.zeros(len(tris), dtype=stl_mesh.Mesh.dtype))
    m.vectors[:] = np.array(tris)
    m.save(str(tmp_path / 'tube.stl'))
    (tmp_path / 'scene.yaml').write_text('meshes:\n  - {name: tube, file: tube.stl}\n')
    (tube,) = load_scene(tmp_path / 'scene.yaml').meshes
    n = np.cross(tube.triangles[:, 1] - tube.triangles[:, 0],
                 tube.triangles[:, 2] - tube.triangles[:, 0])
    out = tube.triangles.mean(axis=1)[:, :2] - centre[:2]
    assert np.all(np.sum(n[:, :2] * out, axis=1) > 0)
    return tube


@pytest.mark.parametrize('kind', ['post', 'mesh'])
def test_an_obstacle_across_the_forearm_is_kept_by_its_capsule_not_by_the_points(
        serpentine, kind, tmp_path):
    """A post (a 10 mm cylinder, the arm outside) or a 20 mm tube of 96 triangles (an STL),
    standing 35 mm ahead of the forearm's middle where the free path brings it nearest: with
    the three monitored points alone the IK passes (every point more than Distmin away) and
    coal finds the forearm's capsule through the obstacle; with the forearm's capsule named,
    the collision chain holds the capsule's point nearest the obstacle (it slides along the
    link) and coal finds the capsule at what the IK keeps (Distmin plus its execution margin)
    or more at every solved point, touching it (to 1e-9 m), the IK's own distance equal to
    coal's to 1e-9 m and the torch on the path to 1e-9 m. The driver's guard, watching the
    capsule, refuses the first motion and accepts the second.
    """
    from roboturb_description.model import limit_arrays
    from roboturb_description.scene import Cylinder, Scene
    from roboturb_msgs_py.interpolation import trajectory_segments
    from roboturb_sim.dynamics import roboturb_dynamics
    from roboturb_sim.guard import check_motion, guard_geometry
    poses, times, free = serpentine
    base = load_scene(None)
    model = roboturb_model()
    caps = arm_volumes(model)
    forearm = [c.name for c in caps].index('forearm')
    if kind == 'post':
        centre, axis = _across_the_forearm(free.q, 0.035 + 0.01)
        obstacle = Cylinder('post', centre, axis, 0.01, 'outside')
        points = Scene(base.distmin, [], base.monitored, [obstacle])
    else:
        centre, _ = _across_the_forearm(free.q, 0.035 + 0.02)
        obstacle = _tube(tmp_path, centre, 0.02)
        points = Scene(base.distmin, [], base.monitored, meshes=[obstacle])
    capsule = dataclasses.replace(points, links=['forearm'])
    results = {}
    for name, scene in (('points', points), ('capsule', capsule)):
        ik = RoboturbIK(scene=scene)
        r = ik.solve(poses, times, Q0)
        results[name] = (ik, r, coal_link_clearances(model, caps, scene, r.q)[:, forearm, 0])
    ik, r, theirs = results['points']
    P = np.array([ik.monitored_points(q) for q in r.q]).reshape(-1, 3)
    assert clearance(P, P, 0.0, obstacle).distance.min() > base.distmin
    assert theirs.min() < 0.0
    ik, r, theirs = results['capsule']
    assert theirs.min() == pytest.approx(ik.settings.distmin, abs=1e-9)
    own = r.distances[:, ik.points.index(next(p for p in ik.points if p[0] == 'forearm')), 0]
    np.testing.assert_allclose(own, theirs, atol=1e-9)
    assert (r.active[:, 0] >= 0).mean() > 0.02
    tool = np.array([ik.tool_pose(q)[:3, 3] for q in r.q])
    assert np.abs(tool - poses[:, :3, 3]).max() < 1e-9
    lim = limit_arrays(model)
    geometry = guard_geometry(capsule, model)
    limits = (lim['lower'], lim['upper'], lim['velocity'], lim['acceleration'])
    for name, refused in (('points', True), ('capsule', False)):
        r = results[name][1]
        coeffs = trajectory_segments(r.t, r.q, r.qd, r.qdd)
        found, _ = check_motion(r.t, coeffs, roboturb_dynamics().arrays(), geometry, limits,
                                base.distmin - 1e-3)
        assert (found is not None) == refused, (name, found)
        if refused:
            assert found.reason.startswith('forearm at ') and obstacle.name in found.reason
