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
    """Layer 1 and the contour in the default scene. With its link volumes (each capsule's ends
    held at Distmin plus the radius, exact for planes) every capsule it names keeps Distmin
    from both walls by coal (the one held touches it: 0 to 1e-9 m). With the monitored points
    alone the elbow is held at Distmin and the 40 mm arm and forearm tubes come 20 mm nearer.
    coal and roboturb_description.distance agree on every sample to 1e-9 m (signed: the
    carriage rides the rail through the band's plane).
    """
    model = roboturb_model()
    caps = arm_volumes(model)
    names = [c.name for c in caps]
    scene, _, with_volumes = _solve(load_scene(None).links, k)
    assert set(scene.links) >= {'arm', 'forearm', 'wrist_1', 'torch'}
    theirs = coal_link_clearances(model, caps, scene, with_volumes.q)
    np.testing.assert_allclose(own_link_clearances(model, caps, scene, with_volumes.q), theirs,
                               atol=1e-9)
    for link in scene.links:
        assert theirs[:, names.index(link)].min() >= scene.distmin - 1e-9, link
    for link in ('arm', 'forearm'):
        assert theirs[:, names.index(link)].min() == pytest.approx(scene.distmin, abs=1e-9)
    _, _, points_only = _solve([], k)
    theirs = coal_link_clearances(model, caps, scene, points_only.q)
    for link in ('arm', 'forearm'):
        radius = caps[names.index(link)].radius
        assert theirs[:, names.index(link)].min() == pytest.approx(scene.distmin - radius,
                                                                   abs=1e-9)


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
    from roboturb_bringup.link_clearance import _coal_capsule_pose
    result = coal.CollisionResult()
    coal.collide(coal.Capsule(caps[forearm].radius, caps[forearm].length),
                 _coal_capsule_pose(A[0, forearm], B[0, forearm]), shape, coal.Transform3s(),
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
    assert s['min_link_clearance_m'] == pytest.approx(scene.distmin, abs=1e-9)
    assert s['joint_7_travel_6d_rad'] == pytest.approx(
        np.abs(np.diff(solved[False].q[:, 6])).sum(), rel=1e-6)
