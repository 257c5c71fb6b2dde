"""Walls that failed before (issue: collision avoidance in a turbine channel), on layer 1 of the
default plan: each either solves with the guarantees or fails naming the point and the wall, and
an independent check proves which (seed 001 §4.4, §7.3).

The independent checks use no solver state: forward kinematics of the model, the torch poses
of the plan, and a search along the arm's self-motion (the rail swept, the six other joints by
least squares on the torch pose, within the joint limits).
"""

import functools
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from roboturb_description.model import initial_configuration, roboturb_model
from roboturb_description.scene import MonitoredPoint, Plane, Scene
from roboturb_ik.plan_ik import plan_poses
from roboturb_ik.roboturb import IKError, RoboturbIK
from roboturb_planner.planner import WeldParameters, plan_weld
from roboturb_sim.blade import blade_grid

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'roboturb_ik' / 'test'))
from serpentine import plane_for_bead  # noqa: E402  (the §7.3 plane, shared with the IK's tests)

Q0 = np.array(initial_configuration(roboturb_model()))
ELBOW = MonitoredPoint('elbow', 'arm', np.array([0.15, 0.0, 0.0]))
TORCH = MonitoredPoint('torch_body', 'wrist_3', np.array([0.0, 0.0, -0.15]))


@functools.lru_cache(maxsize=1)
def default_plan():
    return plan_weld(blade_grid(), WeldParameters()).plan


def layer(k: int):
    """The rows and torch poses of layer k of the default plan (0: the contour)."""
    plan = default_plan()
    rows = plan[plan['layer'] == k]
    return rows, plan_poses(rows)


def layer_1():
    return layer(1)


def _solve(walls, points):
    rows, poses = layer_1()
    ik = RoboturbIK(scene=Scene(0.03, walls, points))
    return ik, ik.solve(poses, rows['t'], Q0, layer=1)


def _check_guarantees(ik, r, poses):
    """Every watched point (a point, a capsule's end or its sliding segment) at Distmin (plus
    its capsule's radius) or more from every wall by FK and roboturb_description.distance,
    the torch on the plan (position 1e-6 m, axis 1e-5 rad), the circuits closed."""
    from roboturb_description.distance import clearance
    B = ik.robot.body_poses(r.q[::5])
    for (name, b, T), end_b, radius in zip(ik.points, ik.ends_b, ik.radii):
        a = (B[:, b] @ T)[:, :3, 3]
        e = a if end_b is None else (B[:, b] @ np.r_[end_b, 1.0])[:, :3]
        for w in ik.walls:
            d = clearance(a, e, radius, w).distance
            assert d.min() >= ik.settings.distmin - 1e-6, (name, w.name, d.min())
    for i in range(0, len(r.q), 7):
        T = ik.tool_pose(r.q[i])
        assert np.linalg.norm(T[:3, 3] - poses[i][:3, 3]) <= 1e-6
        assert np.arccos(min(1.0, T[:3, 2] @ poses[i][:3, 2])) <= 1e-5
    assert r.max_closure <= 1e-9


@pytest.mark.parametrize('y', [0.19, 0.15, 0.10])
def test_walls_across_the_rail_hold_the_elbow(y):
    """The README's former example (y = 0.19 m, normal +y) and y = 0.15, 0.10: with the elbow
    watched they solve (they hit the iteration cap before the rail returned after collision
    control), the elbow held at the wall over most of the layer."""
    ik, r = _solve([Plane('wall', [0.0, y, 0.0], [0.0, 1.0, 0.0])], [ELBOW])
    _check_guarantees(ik, r, layer_1()[1])
    assert np.mean(r.active[:, 0] >= 0) > 0.3


@pytest.mark.parametrize('y', [0.19, 0.15])
def test_walls_in_the_work_region_fail_at_the_torch_as_they_must(y):
    """With the torch body watched too, walls at y = 0.19 and 0.15 cut the region being
    welded: the torch body, fixed by the torch pose, comes within Distmin of them. The IK fails
    naming it, and the independent check agrees: the torch point computed from the plan's
    torch poses alone (no joints) is inside what the IK keeps (Distmin plus its execution
    margin) at the point named, and beyond it before."""
    from roboturb_ik.roboturb import SolverSettings
    kept = 0.03 + SolverSettings().execution_margin
    wall = Plane('wall', [0.0, y, 0.0], [0.0, 1.0, 0.0])
    with pytest.raises(IKError, match=r"torch_body / wall 'wall'.*cannot hold it") as e:
        _solve([wall], [ELBOW, TORCH])
    rows, poses = layer_1()
    ik = RoboturbIK()
    T_wrist3_tip = ik.model.T_tool
    # the torch body in the tip frame: wrist_3's (0, 0, -0.15) = tip frame's T^-1 applied
    p_tip = np.linalg.inv(T_wrist3_tip) @ np.array([0.0, 0.0, -0.15, 1.0])
    torch = poses @ p_tip
    k = e.value.point
    assert wall.distance(torch[k, :3]) < kept + 1e-9
    assert k == 0 or wall.distance(torch[:k, :3]).min() >= kept - 1e-9


def _best_distance_on_the_self_motion(ik, pose, q_start, wall):
    """The largest elbow distance to ``wall`` over the arm's self-motion through q_start with
    the torch at ``pose``: the rail swept from q_start's both ways in 2 mm steps, the other six
    joints by least squares on the pose (continuation), within the joint limits."""
    lim = ik.model.limits

    def residual(q6, rail):
        T = ik.tool_pose(np.concatenate([[rail], q6]))
        return np.concatenate([T[:3, 3] - pose[:3, 3],
                               Rotation.from_matrix(pose[:3, :3].T @ T[:3, :3]).as_rotvec()])
    best = -np.inf
    for end in (lim['joint_1'].upper, lim['joint_1'].lower):
        q6 = q_start[1:].copy()
        for rail in np.arange(q_start[0], end, 0.002 * np.sign(end - q_start[0])):
            sol = least_squares(residual, q6, args=(rail,), xtol=1e-14, ftol=1e-14)
            q = np.concatenate([[rail], sol.x])
            if np.abs(sol.fun).max() > 1e-8 or not all(
                    lim[j.name].lower <= q[i] <= lim[j.name].upper
                    for i, j in enumerate(ik.model.joints)):
                break
            q6 = sol.x
            best = max(best, wall.distance(ik.elbow_point(q)))
    return best


def test_a_side_wall_from_bead_7_has_no_posture_where_the_ik_stops():
    """A side wall facing the arm (normal -x) placed where the free elbow meets it from bead 7:
    the IK stops at a point naming the elbow and the wall, at most one point before the path
    has no posture: along the self-motion at the next point no posture within the joint limits
    keeps the elbow at Distmin (measured: 0.0308 m at best at the point where it stops, where
    the margin is 0.8 mm, 0.0282 m at the next)."""
    rows, poses = layer_1()
    ik = RoboturbIK()
    free = ik.solve(poses, rows['t'], Q0, layer=1)
    elbow = np.array([ik.elbow_point(q) for q in free.q])
    wall = plane_for_bead(elbow, rows['bead'].astype(int), 7, [-1.0, 0.0, 0.0], 0.03)
    wall.name = 'side'
    with pytest.raises(IKError, match=r"elbow / wall 'side'") as e:
        _solve([wall], [ELBOW])
    k = e.value.point
    assert rows['bead'][k] >= 7
    best = [_best_distance_on_the_self_motion(ik, poses[j], free.q[j], wall) for j in (k, k + 1)]
    assert min(best) < 0.03, best


def test_smooth_activation_quarters_the_jump_on_the_main_jobs_layer_1():
    """The default channel scene, layer 1 of the default plan (the main job's path), with the
    thesis's abrupt switch and with smooth activation: the joint-velocity jump at activation
    (what the collision chain adds on the step into its first point, against the free-mode
    trial from the same posture) falls to at most a quarter (measured 0.431 -> 0.035 rad/s),
    and so does the raw change of joint velocity across the switch less the free solution's
    (0.427 -> 0.039 rad/s); both keep the guarantees by FK and hold a point at a wall over
    20 % of the layer or more."""
    from roboturb_description.scene import load_scene
    from roboturb_ik.activation_metrics import activation_jump, switch_velocity_change
    from roboturb_ik.roboturb import SolverSettings
    rows, poses = layer_1()
    free = RoboturbIK().solve(poses, rows['t'], Q0, layer=1)
    jump, raw = {}, {}
    for smooth in (False, True):
        ik = RoboturbIK(scene=load_scene(), settings=SolverSettings(smooth_activation=smooth))
        r = ik.solve(poses, rows['t'], Q0, layer=1)
        _check_guarantees(ik, r, poses)
        assert not r.warnings
        jump[smooth] = activation_jump(r.t, r.q, r.q_free_step, r.active)
        held = r.active[:, 0] >= 0
        on = list(np.flatnonzero(~held[:-1] & held[1:]) + 1)
        raw[smooth] = switch_velocity_change(r.t, r.q, on, free.t, free.q)
        assert held.mean() >= 0.2
    assert jump[False] > 0.1 and jump[True] <= 0.25 * jump[False], jump
    assert raw[True] <= 0.25 * raw[False], raw


@pytest.mark.parametrize('smooth', [False, True])
def test_the_default_channel_holds_on_the_contour(smooth):
    """The contour of the default plan in the default channel scene (both walls, the three
    monitored points and the arm's capsules), abrupt and smooth: every point at Distmin or more
    from both walls by forward kinematics, the torch on the plan (1e-6 m, 1e-5 rad), the
    circuits closed, and collision control acting (the elbow meets the band)."""
    from roboturb_description.scene import load_scene
    from roboturb_ik.roboturb import SolverSettings
    rows, poses = layer(0)
    ik = RoboturbIK(scene=load_scene(), settings=SolverSettings(smooth_activation=smooth))
    r = ik.solve(poses, rows['t'], Q0, layer=0)
    _check_guarantees(ik, r, poses)
    assert (r.active[:, 0] >= 0).mean() > 0.2
