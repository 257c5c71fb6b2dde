"""The Roboturb as data: URDF generated from the model, transforms against scipy, the scene."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from roboturb_description import encoders, kernels, transforms
from roboturb_description.model import (
    encoder_counts,
    initial_configuration,
    limit_arrays,
    roboturb_model,
)
from roboturb_description.scene import SceneError, load_scene, scene_from_dict
from roboturb_description.urdf import urdf_forward_kinematics, urdf_from_model

PKG = Path(__file__).resolve().parents[1]
URDF = PKG / 'urdf' / 'roboturb.urdf'


def urdf_fk(path: Path, q: np.ndarray) -> np.ndarray:
    return urdf_forward_kinematics(path.read_text(), q)


def data_fk(q: np.ndarray) -> np.ndarray:
    """FK from the model data with this package's primitives (frame, Rodrigues)."""
    m = roboturb_model()
    T = np.eye(4)
    for j, qj in zip(m.joints, q):
        if j.kind == 'P':
            M = transforms.rodrigues(j.axis, np.zeros(3), 0.0, qj)
        else:
            M = transforms.rodrigues(j.axis, np.zeros(3), qj)
        T = T @ j.origin @ M
    return T @ m.T_tool


def test_shipped_urdf_is_generated_from_the_data():
    assert URDF.read_text() == urdf_from_model(roboturb_model())


def test_urdf_fk_equals_the_data_fk():
    rng = np.random.default_rng(3)
    Q = rng.uniform(-1.2, 1.2, (50, 7))
    for q in Q:
        np.testing.assert_allclose(urdf_fk(URDF, q), data_fk(q), atol=1e-12)
    # a stack of joint vectors is each one alone
    stack = urdf_fk(URDF, Q.reshape(5, 10, 7))
    assert stack.shape == (5, 10, 4, 4)
    np.testing.assert_allclose(stack.reshape(50, 4, 4), [urdf_fk(URDF, q) for q in Q],
                               atol=1e-15, rtol=0)


def test_limits_encoders_and_initial_posture_are_complete():
    m = roboturb_model()
    lim = limit_arrays(m)
    assert np.all(lim['lower'] < lim['upper'])
    assert np.all(np.isfinite(lim['acceleration'])) and np.all(lim['acceleration'] > 0)
    q0 = np.array(initial_configuration(m))
    assert np.all((q0 > lim['lower']) & (q0 < lim['upper']))
    assert encoder_counts(m).shape == (7,) and np.all(encoder_counts(m) > 0)


def test_rotations_against_scipy():
    rng = np.random.default_rng(1)
    for _ in range(50):
        a = rng.uniform(-1.4, 1.4, 3)
        # thesis XYZ angles: R = Rx Ry Rz, intrinsic x-y-z
        np.testing.assert_allclose(transforms.rxyz_matrix(*a),
                                   Rotation.from_euler('XYZ', a).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(transforms.rxyz_angles(transforms.rxyz_matrix(*a)), a,
                                   atol=1e-12)
        # URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll), extrinsic x-y-z
        np.testing.assert_allclose(transforms.rpy_matrix(a),
                                   Rotation.from_euler('xyz', a).as_matrix(), atol=1e-14)
        np.testing.assert_allclose(transforms.rpy_angles(transforms.rpy_matrix(a)), a, atol=1e-12)
        s = rng.normal(size=3)
        s /= np.linalg.norm(s)
        th = rng.uniform(-3, 3)
        np.testing.assert_allclose(transforms.axis_angle_matrix(s, th),
                                   Rotation.from_rotvec(s * th).as_matrix(), atol=1e-14)
        E = np.zeros((3, 3))
        kernels.axis_rotation(s, th, E)
        np.testing.assert_allclose(E, Rotation.from_rotvec(s * th).as_matrix(), atol=1e-14)
        out = np.zeros(3)
        kernels.rxyz_angles_into(transforms.rxyz_matrix(*a), out, 0)
        np.testing.assert_allclose(out, a, atol=1e-12)
        L = np.zeros((3, 3))
        kernels.rxyz_matrix_into(*a, L)
        np.testing.assert_allclose(L, Rotation.from_euler('XYZ', a).as_matrix(), atol=1e-14)


def test_the_rotation_error_is_the_rotation_vector_from_the_goal():
    """R = exp([e]) R_d gives back e (scipy's rotation vectors as the reference), by the numpy
    function and by its compiled twin, from 1e-12 rad to 3 rad."""
    rng = np.random.default_rng(4)
    for size in (1e-12, 1e-6, 0.1, 1.0, 3.0):
        for _ in range(10):
            axis = rng.normal(size=3)
            e = size * axis / np.linalg.norm(axis)
            R_d = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
            R = Rotation.from_rotvec(e).as_matrix() @ R_d
            np.testing.assert_allclose(transforms.rotation_error(R, R_d), e, rtol=1e-8,
                                       atol=1e-15)
            out = np.zeros(5)
            kernels.rotation_error_into(R, R_d, out, 1)
            np.testing.assert_allclose(out[1:4], e, rtol=1e-8, atol=1e-15)


def test_rodrigues_moves_points_about_the_screw_axis():
    # a point on the axis stays, a point off it turns on a circle and slides by t along s
    s, s0 = np.array([0.0, 0.0, 1.0]), np.array([1.0, 2.0, 0.0])
    T = transforms.rodrigues(s, s0, math.pi / 2, 0.3)
    np.testing.assert_allclose(T @ [1, 2, 5, 1], [1, 2, 5.3, 1], atol=1e-15)
    np.testing.assert_allclose(T @ [2, 2, 0, 1], [1, 3, 0.3, 1], atol=1e-15)
    S = np.array([s, [1.0, 0, 0]])
    B = transforms.rodrigues_batch(S, np.array([s0, s0]), np.array([0.7, -0.2]),
                                   np.array([0.1, 0.0]))
    np.testing.assert_allclose(B[0], transforms.rodrigues(s, s0, 0.7, 0.1), atol=1e-15)
    np.testing.assert_allclose(B[1], transforms.rodrigues(S[1], s0, -0.2), atol=1e-15)
    np.testing.assert_allclose(transforms.inv_h(T) @ T, np.eye(4), atol=1e-15)


def test_pose_from_axes_is_a_right_handed_frame_on_the_torch_axis():
    T = transforms.pose_from_axes(np.array([1.0, 2, 3]), np.array([0, 0, -2.0]),
                                  np.array([1.0, 1, 0.5]))
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1])
    np.testing.assert_allclose(T[:3, 0], np.array([1, 1, 0]) / math.sqrt(2))
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)


def test_quantization_rounds_to_the_nearest_count():
    c = np.array([1000.0, 0.0])
    q = np.array([[0.0004, 0.123], [0.0006, -7.0], [-0.0015, 1.0]])
    np.testing.assert_array_equal(encoders.quantize(q, c)[:, 0], [0.0, 0.001, -0.001])
    np.testing.assert_array_equal(encoders.quantize(q, c)[:, 1], q[:, 1])
    assert kernels.quantize(0.0006, 1000.0) == 0.001 and kernels.quantize(0.3, 0.0) == 0.3


@pytest.mark.parametrize('name', ['scene.yaml', 'scene_planes.yaml', 'scene_chapter7.yaml'])
def test_the_installed_scenes_load(name):
    scene = load_scene(PKG / 'config' / name)
    assert scene.distmin == pytest.approx(0.03)
    assert len(scene.obstacles) >= 1 and len(scene.monitored) >= 1
    links = {j.child for j in roboturb_model().joints}
    assert all(p.link in links for p in scene.monitored)
    for p in scene.planes:
        assert np.linalg.norm(p.normal) == pytest.approx(1.0)


def test_the_default_channel_is_the_curved_next_blade_and_the_band():
    """scene.yaml: the next blade is the default blade's surface carried 0.44 m along its
    normal, curved along the rail (z = 0.16 + (y - 0.25)^2 / 3, r_long 1.5 m), every normal
    towards the repaired blade (-z); the band a 1.2 m cylinder about x, nearest the rail at
    y = 0.08 (scene_planes.yaml's band plane) at the channel's middle.
    """
    scene = load_scene(PKG / 'config' / 'scene.yaml')
    (blade,), (band,) = scene.meshes, scene.cylinders
    v = blade.vertices
    np.testing.assert_allclose(v[:, 2], 0.16 + (v[:, 1] - 0.25) ** 2 / 3.0, atol=1e-7)
    # a parabola's chord is parallel to its tangent halfway: each face's normal is the surface's
    y = blade.triangles[:, :, 1]
    y_mid = 0.5 * (y.min(axis=1) + y.max(axis=1))
    n = np.column_stack([np.zeros_like(y_mid), 2 * (y_mid - 0.25) / 3.0, -np.ones_like(y_mid)])
    np.testing.assert_allclose(blade.normals, n / np.linalg.norm(n, axis=1)[:, None], atol=1e-6)
    assert v[:, 0].min() <= -0.3 + 1e-6 and v[:, 0].max() >= 0.9 - 1e-6
    planes = {p.name: p for p in load_scene(PKG / 'config' / 'scene_planes.yaml').planes}
    middle = np.array([0.3, 0.08, -0.06])
    assert band.free == 'inside'
    assert band.distance(middle) == pytest.approx(0.0, abs=1e-12)
    assert planes['band'].distance(middle) == pytest.approx(0.0, abs=1e-12)
    # at the blades' surfaces the band closes in along the rail by R - sqrt(R^2 - 0.22^2)
    at_blade = middle + [0.0, 1.2 - np.sqrt(1.2 ** 2 - 0.22 ** 2), -0.22]
    assert band.distance(at_blade) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize('data, message', [
    ({'distmin': -1}, 'distmin must be positive'),
    ({'planes': [{'point': [0, 0, 0], 'normal': [0, 0, 0]}]}, r'plane .*normal must be'),
    ({'planes': [{'point': [0, 0], 'normal': [0, 0, 1]}]}, r'planes\[0\]\.point'),
    ({'monitored': [{'xyz': [0, 0, 0]}]}, r"monitored\[0\]: missing key 'link'"),
    ({'planes': 3}, 'planes must be a list'),
    ('text', 'expected a mapping'),
])
def test_bad_scenes_are_refused_with_the_field(data, message):
    with pytest.raises(SceneError, match=message):
        scene_from_dict(data, 'test.yaml')


def test_missing_scene_file_is_named(tmp_path):
    with pytest.raises(SceneError, match='cannot be read'):
        load_scene(tmp_path / 'nope.yaml')


def test_the_transform_tree_composes_to_the_urdf_kinematics():
    """tf_tree (what /tf carries) against the URDF read by ElementTree + scipy, random q."""
    from roboturb_description.model import roboturb_model
    from roboturb_description.tf_tree import link_poses, link_transforms, static_transforms
    from roboturb_description.urdf import installed_urdf_path, urdf_chain
    model = roboturb_model()
    urdf = installed_urdf_path().read_text()
    rng = np.random.default_rng(3)
    links = [j.child for j in model.joints] + [model.tool_name]
    chains = {link: urdf_chain(urdf, link) for link in links}
    for q in rng.uniform(-1.0, 1.0, (20, 7)):
        poses = link_poses(model, q)
        for link in links:      # (the URDF text carries 12 significant digits)
            np.testing.assert_allclose(poses[link], chains[link](q), atol=1e-10, rtol=0)
    assert [c for _, c, _ in link_transforms(model, np.zeros(7))] == links[:-1]
    assert [(p, c) for p, c, _ in static_transforms(model)] == [('wrist_3', 'torch_tip')]


def test_compiled_link_frames_are_the_tf_tree_s():
    """kernels.link_frames_into (the forward kinematics of the driver, its guard and the
    dynamics) gives every link frame of tf_tree.link_poses (the /tf tree), at random q."""
    from roboturb_description.model import PRISMATIC
    from roboturb_description.tf_tree import link_poses
    model = roboturb_model()
    J = model.joints
    oR = np.array([j.origin[:3, :3] for j in J])
    op = np.array([j.origin[:3, 3] for j in J])
    ax = np.array([j.axis for j in J])
    prism = np.array([j.kind == PRISMATIC for j in J], dtype=np.int64)
    R, p = np.empty((len(J), 3, 3)), np.empty((len(J), 3))
    for q in np.random.default_rng(5).uniform(-2.0, 2.0, (20, len(J))):
        kernels.link_frames_into(oR, op, ax, prism, q, R, p)
        poses = link_poses(model, q)
        for k, j in enumerate(J):
            np.testing.assert_allclose(R[k], poses[j.child][:3, :3], atol=1e-14, rtol=0)
            np.testing.assert_allclose(p[k], poses[j.child][:3, 3], atol=1e-14, rtol=0)


def test_the_compiled_spd_solve_is_lapacks_and_refuses_an_indefinite_matrix():
    rng = np.random.default_rng(7)
    G = rng.normal(size=(7, 7))
    A = G @ G.T + 0.1 * np.eye(7)
    B = rng.normal(size=(6, 7)).T                  # a transposed view, as the laws' J^T
    X = kernels.spd_solve(A, B)
    np.testing.assert_allclose(A @ X, B, rtol=0, atol=1e-11)
    np.testing.assert_allclose(X, np.linalg.solve(A, B), rtol=1e-9, atol=0)
    with pytest.raises(np.linalg.LinAlgError, match='not positive definite'):
        kernels.spd_solve(np.diag([1.0, -1.0, 1.0]), np.ones((3, 1)))
