"""Two pairs held at once (issue 25; seed 001, eq. 4.22 in two circuits): with the torch free
about an axis off the wrist centre (a gooseneck torch) the Roboturb has two redundant degrees,
and where two walls press the elbow at once circuit 3 holds the second beside the first.
"""

import functools

import numpy as np
import pytest
from serpentine import serpentine_poses

from roboturb_description.model import gooseneck_torch, initial_configuration, roboturb_model
from roboturb_description.scene import MonitoredPoint, Plane, Scene
from roboturb_description.urdf import urdf_forward_kinematics, urdf_from_model
from roboturb_ik.roboturb import IKError, RoboturbIK, SolverSettings
from roboturb_ik.solver_state import MODE_TWO_PAIRS

BENT = gooseneck_torch()
STRAIGHT, NECK, BEND = 0.20, 0.12, np.radians(30.0)        # gooseneck_torch's defaults
Q0 = np.array(initial_configuration(BENT))
Q0[6] += np.pi                   # the neck turned so that the elbow starts in the corner
ELBOW = MonitoredPoint('elbow', 'arm', np.array([0.15, 0.0, 0.0]))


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


@functools.lru_cache(maxsize=1)
def _path():
    """The serpentine from the bent torch's start and its free-mode elbow."""
    ik = RoboturbIK(BENT)
    poses, times, _ = serpentine_poses(ik.tool_pose(Q0))
    free = ik.solve(poses, times, Q0)
    return poses, times, np.array([ik.elbow_point(q) for q in free.q])


def _corner(depth: float = 0.02) -> Scene:
    """Two planes across each other, each ``depth`` m inside Distmin of the free elbow's
    farthest reach towards it (as test_roboturb's two-wall refusal)."""
    _, _, elbow = _path()
    y = elbow[:, 1].min() + depth - 0.03
    x = elbow[:, 0].min() + depth - 0.03
    return Scene(0.03, [Plane('band', (0.0, y, 0.0), (0.0, 1.0, 0.0)),
                        Plane('blade_b', (x, 0.0, 0.0), (1.0, 0.0, 0.0))], [ELBOW])


def test_two_walls_the_6d_task_refuses_are_held_at_once_with_the_torch_axis_free():
    """The 6-D task cannot hold the elbow at both planes (one redundant degree); with the
    axis free the same path solves, the elbow at Distmin from both planes where both are held
    (their distance by the plane's equation: an analytic reference), every distance at least
    Distmin, the torch tip and axis on the path by the URDF's FK (an independent one)."""
    poses, times, _ = _path()
    scene = _corner()
    with pytest.raises(IKError, match='both need the collision chain'):
        RoboturbIK(BENT, SolverSettings(torch_axis_free=False), scene=scene).solve(
            poses, times, Q0)
    ik = RoboturbIK(BENT, scene=scene)
    r = ik.solve(poses, times, Q0)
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
    urdf = urdf_from_model(BENT)
    T = np.array([urdf_forward_kinematics(urdf, q) for q in r.q])
    np.testing.assert_allclose(T[:, :3, 3], poses[:, :3, 3], atol=1e-9)
    assert np.linalg.norm(np.cross(T[:, :3, 2], poses[:, :3, 2]), axis=1).max() <= 1e-9
    assert r.max_closure <= 1e-9
    assert np.all(r.cond[two] < ik.settings.cond_max) and np.isfinite(r.cond).all()


def test_the_two_pair_branch_is_the_python_oracle():
    """The compiled branch (two_pairs_kernel) decides as the oracle (test/python_decision.py)
    written over the same primitives: the same modes, pairs and switches, the joints and
    distances to 1e-12 (as test_roboturb's other axis-free comparison: the torch free about
    its axis, the compiled step's sums are not the oracle's to the bit)."""
    from python_decision import PythonIK
    poses, times, _ = _path()
    a, b = (kind(BENT, scene=_corner()).solve(poses, times, Q0)
            for kind in (RoboturbIK, PythonIK))
    assert (a.mode == MODE_TWO_PAIRS).any()
    assert a.switches == b.switches
    for name in ('mode', 'active', 'active2'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    for name in ('q', 'distances', 'free_distance'):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-12, rtol=0,
                                   err_msg=name)
