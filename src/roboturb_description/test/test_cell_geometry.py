"""Scene v3 and the arm's volumes (ARCHITECTURE.md, "The robot and the cell as data"): capsules
as data and in the URDF, cylinders and mesh walls read from STL/PLY files and refused with a
reason, and capsule clearances checked against coal (the maintained successor of hpp-fcl) and
against closed forms.
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from roboturb_description.distance import clearance, clearance_table
from roboturb_description.model import roboturb_model
from roboturb_description.scene import Cylinder, Mesh, Plane, SceneError, load_scene
from roboturb_description.tf_tree import link_poses
from roboturb_description.urdf import urdf_from_model
from roboturb_description.volumes import arm_volumes, capsule_segments

coal = pytest.importorskip('coal')


def sheet(h=25, w=30, size=1.0, z0=0.2, amp=0.05):
    """A wavy open sheet z = f(x, y) of (h - 1) (w - 1) 2 triangles, normals down (-z)."""
    x, y = np.meshgrid(np.linspace(-size / 2, size / 2, w), np.linspace(-size / 2, size / 2, h))
    z = z0 + amp * np.sin(3 * x) * np.cos(2 * y)
    V = np.stack([x, y, z], -1).reshape(-1, 3)
    F = []
    for i in range(h - 1):
        for j in range(w - 1):
            a = i * w + j
            F += [[a, a + w, a + 1], [a + 1, a + w, a + w + 1]]
    return V, np.array(F)


def coal_capsule(a, b, r):
    """A coal capsule on segment a-b (coal's capsule lies along its local z, centred)."""
    L = float(np.linalg.norm(b - a))
    z = (b - a) / L
    x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    return coal.Capsule(r, L), coal.Transform3s(np.stack([x, np.cross(z, x), z], 1), (a + b) / 2)


def coal_distance(g1, T1, g2):
    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-9          # at 1e-12 its GJK can fail (-DBL_MAX) on a cylinder
    return coal.distance(g1, T1, g2, coal.Transform3s(), req, coal.DistanceResult())


def test_every_link_has_a_capsule_and_the_urdf_carries_them():
    """Each moving link and the torch body has a capsule; the URDF's <collision> elements are
    those capsules: per capsule a cylinder whose two end caps' centres are the segment's ends
    (by the URDF's own origin and rpy, read with scipy) and a sphere of the same radius there.
    """
    model = roboturb_model()
    caps = arm_volumes(model)
    assert {c.link for c in caps} >= {j.child for j in model.joints}
    assert 'torch' in {c.name for c in caps}
    root = ET.fromstring(urdf_from_model(model))
    for cap in caps:
        link = root.find(f"link[@name='{cap.link}']")
        els = {c.get('name'): c for c in link.findall('collision')}
        for end in ('a', 'b') if cap.length > 0 else ('',):
            el = els[f'{cap.name}_{end}' if end else cap.name]
            xyz = [float(v) for v in el.find('origin').get('xyz').split()]
            np.testing.assert_allclose(xyz, getattr(cap, end or 'a'), atol=1e-12)
            assert float(el.find('geometry/sphere').get('radius')) == cap.radius
        if cap.length > 0:
            el = els[cap.name]
            o = el.find('origin')
            R = Rotation.from_euler('xyz', [float(v) for v in o.get('rpy').split()]).as_matrix()
            mid = np.array([float(v) for v in o.get('xyz').split()])
            L = float(el.find('geometry/cylinder').get('length'))
            np.testing.assert_allclose(mid - R[:, 2] * L / 2, cap.a, atol=1e-10)
            np.testing.assert_allclose(mid + R[:, 2] * L / 2, cap.b, atol=1e-10)


def test_capsules_ride_on_their_links():
    """capsule_segments: the ends in the root frame are T_root_link(q) applied to a and b."""
    model = roboturb_model()
    caps = arm_volumes(model)
    Q = np.random.default_rng(2).uniform(-1, 1, (5, 7))
    A, B = capsule_segments(model, caps, Q)
    for i, q in enumerate(Q):
        poses = link_poses(model, q)
        for c, cap in enumerate(caps):
            np.testing.assert_allclose(A[i, c], (poses[cap.link] @ np.r_[cap.a, 1])[:3])
            np.testing.assert_allclose(B[i, c], (poses[cap.link] @ np.r_[cap.b, 1])[:3])


@pytest.mark.parametrize('change, reason', [
    ({'kind': 'H'}, "joint 'joint_3' is H"),
    ({'parent': 'roboturb_base'}, "joint 'joint_3' hangs from 'roboturb_base'")])
def test_the_compiled_chain_takes_a_serial_chain_of_revolute_and_prismatic_joints(change,
                                                                                 reason):
    """chain_arrays (what capsule_segments' compiled forward kinematics takes) names the joint
    that makes a model no serial R/P chain."""
    import copy
    import dataclasses

    from roboturb_description.model import chain_arrays
    model = copy.copy(roboturb_model())
    model.joints = [dataclasses.replace(j, **change) if j.name == 'joint_3' else j
                    for j in model.joints]
    with pytest.raises(ValueError, match=reason):
        chain_arrays(model)


def random_segments(n, rng, lo=(-0.3, 0.15, -0.2), hi=(0.3, 0.5, 0.1)):
    A = rng.uniform(lo, hi, (n, 3))
    return A, A + 0.1 * rng.normal(size=(n, 3))


def test_plane_and_mesh_clearance_agree_with_coal():
    """Capsule to a tilted plane (coal Halfspace) and to a curved open sheet (coal BVH): the
    same distance to 1e-9 m wherever the capsule is clear; the closest points are a distance
    plus the radius apart along the normal.
    """
    rng = np.random.default_rng(0)
    plane = Plane('w', [0, 0.08, 0], [0, 1, 0.2])
    V, F = sheet()
    mesh = Mesh('sheet', 'sheet', V, F)
    halfspace = coal.Halfspace(plane.normal, float(plane.normal @ plane.point))
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(F), len(V))
    bvh.addVertices(V)
    bvh.addTriangles(F)
    bvh.endModel()
    A, B = random_segments(200, rng)
    r = 0.02
    for obstacle, geometry in ((plane, halfspace), (mesh, bvh)):
        c = clearance(A, B, r, obstacle)
        clear = c.distance > 0
        assert clear.sum() > 150
        ours = c.distance[clear]
        theirs = [coal_distance(*coal_capsule(a, b, r), geometry)
                  for a, b in zip(A[clear], B[clear])]
        np.testing.assert_allclose(ours, theirs, atol=1e-9)
        gap = np.sum((c.on_segment - c.on_obstacle) * c.normal, axis=1)
        np.testing.assert_allclose(gap[clear], ours + r, atol=1e-9)


def test_cylinder_clearance_agrees_with_coal_outside_and_sampling_inside():
    """Outside a post: coal's Cylinder (3 m long: at 100 m its GJK lands 3 mm off at a tight
    tolerance) to 1e-9 m. Inside a band (what coal has no
    shape for): the densest sampling of the segment by the point distance R - rho, to 1e-6 m.
    """
    rng = np.random.default_rng(1)
    post = Cylinder('post', [0.5, 0.5, 0], [0, 0.3, 1], 0.3, 'outside')
    R = Rotation.align_vectors([post.axis], [[0, 0, 1]])[0].as_matrix()
    geometry = coal.Cylinder(0.3, 3.0)
    A, B = random_segments(200, rng, (0.0, 0.0, -0.2), (1.0, 1.0, 0.2))
    c = clearance(A, B, 0.01, post)
    clear = c.distance > 0
    assert clear.sum() > 50
    theirs = []
    for a, b in zip(A[clear], B[clear]):
        g, T = coal_capsule(R.T @ (a - post.point), R.T @ (b - post.point), 0.01)
        theirs.append(coal_distance(g, T, geometry))
    np.testing.assert_allclose(c.distance[clear], theirs, atol=2e-9)     # GJK's tolerance
    band = Cylinder('band', [0, 0, 0], [0, 0, 1], 1.2, 'inside')
    A, B = random_segments(200, rng, (-0.8, -0.8, -1), (0.8, 0.8, 1))
    s = np.linspace(0, 1, 20001)
    sampled = np.array([band.distance(a + s[:, None] * (b - a)).min() for a, b in zip(A, B)])
    np.testing.assert_allclose(clearance(A, B, 0.0, band).distance, sampled, atol=1e-6)
    assert np.all(clearance(A, B, 0.0, band).distance <= sampled + 1e-12)


def test_a_capsule_through_a_wall_is_inside():
    """Signs: a segment crossing a mesh face or a plane, or behind a mesh, is negative."""
    V, F = sheet()
    mesh = Mesh('sheet', 'sheet', V, F)
    A, B = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.5]]), np.array([[0.0, 0.0, 0.5],
                                                                   [0.1, 0.0, 0.6]])
    d = clearance(A, B, 0.01, mesh).distance
    assert d[0] == pytest.approx(-0.01) and d[1] < -0.2
    wall = Plane('w', [0, 0, 0.2], [0, 0, -1])
    assert clearance(A, B, 0.01, wall).distance[0] == pytest.approx(-0.3 - 0.01)


def write_stl(path, V, F, ascii_=False):
    from stl import Mode, mesh
    m = mesh.Mesh(np.zeros(len(F), dtype=mesh.Mesh.dtype))
    m.vectors[:] = V[F]
    m.update_normals()
    m.save(str(path), mode=Mode.ASCII if ascii_ else Mode.BINARY)


def write_ply(path, V, F):
    lines = ['ply', 'format ascii 1.0', f'element vertex {len(V)}', 'property float x',
             'property float y', 'property float z', f'element face {len(F)}',
             'property list uchar int vertex_indices', 'end_header']
    lines += [' '.join(f'{v:.9f}' for v in p) for p in V]
    lines += ['3 ' + ' '.join(str(i) for i in f) for f in F]
    path.write_text('\n'.join(lines) + '\n')


def scene_file(folder: Path, meshes, extra='') -> Path:
    body = 'distmin: 0.03\nmeshes:\n' + ''.join(f'  - {{name: {n}, file: {f}}}\n'
                                               for n, f in meshes) + extra
    path = folder / 'scene.yaml'
    path.write_text(body)
    return path


@pytest.mark.parametrize('kind', ['binary_stl', 'ascii_stl', 'ply'])
def test_a_mesh_wall_is_read_from_stl_and_ply(tmp_path, kind):
    """numpy-stl writes the sheet (binary and ASCII), a PLY is written by hand; the scene reads
    it back relative to its own folder: the same triangles, normals by the vertex order.
    """
    V, F = sheet(6, 7)
    (tmp_path / 'walls').mkdir()
    name = 'walls/blade.ply' if kind == 'ply' else 'walls/blade.stl'
    if kind == 'ply':
        write_ply(tmp_path / name, V, F)
    else:
        write_stl(tmp_path / name, V, F, ascii_=kind == 'ascii_stl')
    scene = load_scene(scene_file(tmp_path, [('blade', name)],
                                  'cylinders:\n  - {name: band, point: [0, 0, 0], '
                                  'axis: [0, 0, 2], radius: 1.2, free: inside}\n'))
    (mesh,) = scene.meshes
    assert len(mesh.faces) == len(F) and len(mesh.vertices) == len(V)
    got = {tuple(np.round(t, 6).ravel()) for t in mesh.triangles}
    want = {tuple(np.round(t, 6).ravel()) for t in V[F]}
    assert got == want
    assert np.all(mesh.normals[:, 2] < 0)
    assert [o.name for o in scene.obstacles] == ['band', 'blade']
    assert clearance_table(scene, np.zeros((1, 3)), np.zeros((1, 3)), 0.0).shape == (1, 2)


def test_bad_mesh_files_are_refused_with_their_name_and_reason(tmp_path):
    """Each in well under a second and without memory blow-up: headers that claim billions of
    triangles included."""
    V, F = sheet(4, 4)
    cases = {}
    (tmp_path / 'garbage.stl').write_bytes(b'\x00\x01solid nothing' * 3)
    cases['garbage.stl'] = 'not a valid STL|no triangles'
    (tmp_path / 'empty.stl').write_bytes(b'')
    cases['empty.stl'] = 'not a valid STL|no triangles'
    write_ply(tmp_path / 'empty.ply', np.zeros((0, 3)), np.zeros((0, 3), int))
    cases['empty.ply'] = 'no triangles|not a valid PLY'
    fin = np.concatenate([F, [[0, 1, 5]]])                       # a third face on edge 0-1
    write_stl(tmp_path / 'fin.stl', V, fin)
    cases['fin.stl'] = 'non-manifold: the edge between vertices'
    flipped = F.copy()
    flipped[3] = flipped[3, ::-1]
    write_stl(tmp_path / 'flipped.stl', V, flipped)
    cases['flipped.stl'] = 'non-manifold: triangles .* the same way'
    write_ply(tmp_path / 'flat.ply', V, np.concatenate([F, [[0, 0, 1]]]))
    cases['flat.ply'] = 'degenerate'
    (tmp_path / 'claims.stl').write_bytes(b'\0' * 80 + (4_000_000_000).to_bytes(4, 'little')
                                          + b'\0' * 100)
    cases['claims.stl'] = 'claims 4000000000 triangles'
    (tmp_path / 'huge.ply').write_text('ply\nformat ascii 1.0\nelement vertex 10000000000\n'
                                       'property float x\nproperty float y\nproperty float z\n'
                                       'element face 1\nproperty list uchar int vertex_indices\n'
                                       'end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n')
    cases['huge.ply'] = 'no triangles|not a valid PLY'
    (tmp_path / 'wall.obj').write_text('v 0 0 0\n')
    cases['wall.obj'] = 'unknown format'
    cases['missing.stl'] = 'cannot be read'
    for name, reason in cases.items():
        with pytest.raises(SceneError, match=rf"meshes\[0\] \(wall\): mesh file '.*{name}'") \
                as e:
            load_scene(scene_file(tmp_path, [('wall', name)]))
        assert __import__('re').search(reason, str(e.value)), (name, str(e.value))


@pytest.mark.parametrize('entry, message', [
    ('cylinders: [{point: [0, 0, 0], axis: [0, 0, 1], radius: -1}]', 'radius must be positive'),
    ('cylinders: [{point: [0, 0, 0], axis: [0, 0, 0], radius: 1}]', 'axis must be'),
    ('cylinders: [{point: [0, 0, 0], axis: [0, 0, 1], radius: 1, free: above}]',
     'free must be one of'),
    ('meshes: [{name: m}]', r"meshes\[0\]: missing key 'file'"),
    ('links: arm', 'links must be a list'),
])
def test_bad_v3_entries_are_refused_with_the_field(tmp_path, entry, message):
    path = tmp_path / 's.yaml'
    path.write_text(entry + '\n')
    with pytest.raises(SceneError, match=message):
        load_scene(path)


def _compiled(A, B, walls):
    """distance_kernel.segment_distance of each segment A-B (K, 3) to each wall: distance,
    closest point on the segment, normal, s (K, W, ...)."""
    from roboturb_description.distance_kernel import segment_distance_of
    from roboturb_description.mesh_tree import wall_tree
    from roboturb_description.scene import wall_arrays
    kind, u, off, c = wall_arrays(walls)
    root, tree = wall_tree(walls)
    K, W = len(A), len(walls)
    d, X, N, S = np.empty((K, W)), np.empty((K, W, 3)), np.empty((K, W, 3)), np.empty((K, W))
    for k in range(K):
        for w in range(W):
            d[k, w], S[k, w] = segment_distance_of((kind[w], u[w], off[w], c[w], root[w]), tree,
                                                A[k], B[k], X[k, w], N[k, w])
    return d, X, N, S


def test_the_compiled_segment_distance_is_distance_py_and_coal(tmp_path):
    """distance_kernel.segment_distance, which the IK and the guard use, against distance.py
    (numpy, face by face) for a plane, a band, a post and a curved sheet of 1 392 triangles
    walked through its tree: the same distance to 1e-12 m, the same closest point on the
    segment and normal to 1e-9, x = a + s (b - a); against coal (BVH, Cylinder) to 1e-9 m on
    the post and the sheet. Segments whose closest point is inside them are among those
    checked (a post's, a sheet's: s strictly between 0 and 1).
    """
    rng = np.random.default_rng(3)
    V, F = sheet(25, 30, amp=0.08)
    walls = [Plane('p', [0, 0.08, 0], [0, 1, 0.2]),
             Cylinder('band', [0, 1.2, 0], [0, 0, 1], 1.0),
             Cylinder('post', [0.05, 0.3, 0], [0.1, 0, 1], 0.03, 'outside'),
             Mesh('sheet', 'sheet', V, F)]
    A, B = random_segments(150, rng)
    # segments passing the post and running under the sheet: nearest inside them
    mid = np.column_stack([rng.uniform(-0.05, 0.15, 40), rng.uniform(0.32, 0.45, 40),
                           rng.uniform(-0.1, 0.1, 40)])
    run = np.column_stack([rng.normal(size=(40, 2)), 0.05 * rng.normal(size=40)])
    run = 0.15 * run / np.linalg.norm(run, axis=1)[:, None]
    A, B = np.vstack([A, mid - run]), np.vstack([B, mid + run])
    mid[:, 2] = rng.uniform(0.05, 0.1, 40)
    A, B = np.vstack([A, mid - run]), np.vstack([B, mid + run])
    d, X, N, S = _compiled(A, B, walls)
    for w, wall in enumerate(walls):
        c = clearance(A, B, 0.0, wall)
        np.testing.assert_allclose(d[:, w], c.distance, atol=1e-12, rtol=0, err_msg=wall.name)
        ok = np.abs(c.distance) > 1e-9
        np.testing.assert_allclose(X[ok, w], c.on_segment[ok], atol=1e-9, err_msg=wall.name)
        np.testing.assert_allclose(N[ok, w], c.normal[ok], atol=1e-9, err_msg=wall.name)
        np.testing.assert_allclose(X[:, w], A + S[:, w, None] * (B - A), atol=1e-12)
    for w in (2, 3):
        assert ((S[:, w] > 1e-6) & (S[:, w] < 1 - 1e-6)).sum() > 10
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(F), len(V))
    bvh.addVertices(V)
    bvh.addTriangles(F)
    bvh.endModel()
    post = walls[2]
    cyl = coal.Cylinder(post.radius, 3.0)
    z = post.axis
    x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    T_post = coal.Transform3s(np.stack([x, np.cross(z, x), z], 1), post.point)
    r = 0.02
    for k in np.flatnonzero((d[:, 2] > r) & (d[:, 3] > r)):
        g, T = coal_capsule(A[k], B[k], r)
        req = coal.DistanceRequest()
        req.gjk_tolerance = 1e-9
        theirs = coal.distance(g, T, cyl, T_post, req, coal.DistanceResult())
        assert d[k, 2] - r == pytest.approx(theirs, abs=1e-9)
        assert d[k, 3] - r == pytest.approx(coal_distance(g, T, bvh), abs=1e-9)


def test_the_mesh_tree_holds_every_triangle_once_inside_its_boxes():
    """mesh_tree: every face of two meshes in exactly one leaf, each node's box holding its
    triangles, each mesh's triangles under its own root; with no mesh an empty tree."""
    from roboturb_description.mesh_tree import LEAF, wall_tree
    V, F = sheet(12, 9)
    meshes = [Mesh('a', 'a', V, F), Mesh('b', 'b', V + 1.0, F[:7])]
    root, tree = wall_tree([Plane('p', [0, 0, 0], [0, 0, 1]), *meshes])
    assert root[0] == -1 and root[1] >= 0 and root[2] > root[1]
    for m, top in zip(meshes, root[1:]):
        seen, todo = [], [top]
        while todo:
            k = todo.pop()
            lo, hi = tree.lo[k], tree.hi[k]
            if tree.child[k, 0] < 0:
                assert 1 <= tree.count[k] <= LEAF
                T = tree.tri[tree.start[k]:tree.start[k] + tree.count[k]]
                assert np.all(T >= lo - 1e-15) and np.all(T <= hi + 1e-15)
                seen += [tuple(t.ravel()) for t in T]
            else:
                todo += list(tree.child[k])
                for ch in tree.child[k]:
                    assert np.all(tree.lo[ch] >= lo) and np.all(tree.hi[ch] <= hi)
        assert sorted(seen) == sorted(tuple(t.ravel()) for t in m.triangles)
    np.testing.assert_allclose(np.linalg.norm(tree.normal, axis=1), 1.0)
    assert wall_tree([])[1].tri.shape == (0, 3, 3)


def test_capsules_slide_where_a_post_or_a_mesh_is(tmp_path):
    """volumes.watched_points: in a scene of planes and bands a capsule is its two ends; with
    a post or a mesh, one segment (its point nearest each wall is watched)."""
    from roboturb_description.volumes import watched_points
    model = roboturb_model()
    path = tmp_path / 's.yaml'
    path.write_text('cylinders: [{name: band, point: [0, 0, 0], axis: [0, 0, 1], radius: 1}]\n'
                    'links: [arm]\n')
    assert [p.name for p in watched_points(load_scene(path), model)] == ['arm:a', 'arm:b']
    path.write_text('cylinders: [{name: post, point: [0, 0, 0], axis: [0, 0, 1], radius: 0.1,'
                    ' free: outside}]\nlinks: [arm]\n')
    (arm,) = watched_points(load_scene(path), model)
    cap = next(c for c in arm_volumes(model) if c.name == 'arm')
    assert arm.name == 'arm' and np.array_equal(arm.xyz, cap.a) and np.array_equal(arm.xyz_b,
                                                                                    cap.b)


def test_the_markers_show_every_obstacle_as_the_ik_would_see_it():
    """/roboturb/scene/markers: a slab per plane, the cylinder's sleeve on its surface (every
    corner at the radius from the axis), the mesh's own triangles (TRIANGLE_LIST), each with
    a label; ids 2 k, 2 k + 1 in the order of scene.obstacles.
    """
    from std_msgs.msg import Header
    from visualization_msgs.msg import Marker

    from roboturb_description.scene import Scene
    from roboturb_msgs_py.scene_markers import scene_markers
    V, F = sheet(4, 5)
    band = Cylinder('band', [0.1, 0, 0], [0, 0.6, 0.8], 1.2, 'inside')
    scene = Scene(0.03, [Plane('wall', [0, 0.08, 0], [0, 1, 0])], [], [band],
                  [Mesh('blade', 'blade.stl', V, F)])
    markers = scene_markers(scene, Header(frame_id='roboturb_base')).markers
    assert markers[0].action == Marker.DELETEALL
    shapes = {m.id: m for m in markers[1:] if m.type != Marker.TEXT_VIEW_FACING}
    labels = {m.id: m.text for m in markers[1:] if m.type == Marker.TEXT_VIEW_FACING}
    assert labels == {1: 'wall', 3: 'band', 5: 'blade'}
    assert [shapes[k].type for k in (0, 2, 4)] == [Marker.CUBE, Marker.TRIANGLE_LIST,
                                                   Marker.TRIANGLE_LIST]
    sleeve = np.array([[p.x, p.y, p.z] for p in shapes[2].points])
    assert len(sleeve) % 3 == 0
    np.testing.assert_allclose(band.distance(sleeve), 0.0, atol=1e-12)
    corners = np.array([[p.x, p.y, p.z] for p in shapes[4].points]).reshape(-1, 3, 3)
    np.testing.assert_allclose(corners, V[F])
