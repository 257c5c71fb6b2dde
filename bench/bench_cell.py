"""The cell's geometry: layer 1 of the default plan in the default scene (the band a cylinder,
the next blade a mesh: each capsule a sliding segment), with the link capsules it names and
with the three monitored points alone; the same channel with both walls as planes
(scene_planes.yaml: each capsule's ends watched), and with those planes given as flat meshes
(the distances through the compiled tree); the report's coal check per sample; the
capsule-to-mesh distance per face, numpy and compiled.

    source scripts/env.sh && python bench/bench_cell.py
"""

import dataclasses
import time

import numpy as np

from roboturb_bringup.link_clearance import coal_link_clearances
from roboturb_description.distance import clearance
from roboturb_description.model import initial_configuration, roboturb_model
from roboturb_description.scene import Mesh, default_scene_path, load_scene
from roboturb_description.volumes import arm_volumes, capsule_segments
from roboturb_ik.plan_ik import plan_poses
from roboturb_ik.roboturb import RoboturbIK
from roboturb_planner.planner import WeldParameters, plan_weld
from roboturb_sim.blade import blade_grid


def best_of(f, runs=5):
    best, out = np.inf, None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return out, best


def plane_mesh(plane, size=1.6, cells=40) -> Mesh:
    """A flat square of 2 cells^2 triangles on ``plane`` about its point, wound so that the
    normals are the plane's.
    """
    n = plane.normal
    u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    s = np.linspace(-size / 2, size / 2, cells + 1)
    a, b = np.meshgrid(s, s)
    V = plane.point + a.reshape(-1, 1) * u + b.reshape(-1, 1) * v
    k = cells + 1
    corners = [i * k + j for i in range(cells) for j in range(cells)]
    F = np.array([[c, c + 1, c + k] for c in corners] + [[c + 1, c + k + 1, c + k]
                                                         for c in corners])
    return Mesh(plane.name, '', V, F)


def compiled_mesh_distance(mesh, A, B) -> tuple[float, float]:
    """Seconds per query of distance_kernel.segment_distance for segments A-B (k, 3) to
    ``mesh``: called from Python, and in a compiled loop (the query alone).
    """
    from numba import njit

    from roboturb_description.distance_kernel import segment_distance, segment_distance_of
    from roboturb_description.mesh_tree import wall_tree
    from roboturb_description.scene import wall_arrays

    @njit
    def loop(wall, tree, A, B):
        x, n = np.empty(3), np.empty(3)
        total = 0.0
        for i in range(A.shape[0]):
            total += segment_distance(wall, tree, A[i], B[i], x, n)[0]
        return total

    kind, u, off, c = wall_arrays([mesh])
    root, tree = wall_tree([mesh])
    wall = (kind[0], u[0], off[0], c[0], root[0])
    x, n = np.empty(3), np.empty(3)
    segment_distance_of(wall, tree, A[0], B[0], x, n)
    loop(wall, tree, A[:1], B[:1])

    def run():
        for a, b in zip(A, B):
            segment_distance_of(wall, tree, a, b, x, n)
    _, s_python = best_of(run, 3)
    _, s_loop = best_of(lambda: loop(wall, tree, A, B), 5)
    return s_python / len(A), s_loop / len(A)


def main() -> None:
    plan = plan_weld(blade_grid(), WeldParameters()).plan
    rows = plan[plan['layer'] == 1]
    poses = plan_poses(rows)
    q0 = np.array(initial_configuration(roboturb_model()))
    channel = load_scene(None)
    scene = load_scene(default_scene_path('scene_planes.yaml'))
    for name, links, cell in (('capsules', channel.links, channel), ('points only', [], channel),
                              ('planes', scene.links, scene)):
        ik = RoboturbIK(scene=dataclasses.replace(cell, links=links))
        ik.solve(poses[:5], rows['t'][:5], q0, layer=1)
        r, s = best_of(lambda: ik.solve(poses, rows['t'], q0, layer=1))
        print(f'layer 1 ({len(rows)} points), {name:11s} ({len(ik.points)} watched points): '
              f'{s * 1e3:6.1f} ms, held {100 * np.mean(r.active[:, 0] >= 0):.1f} %')
        if name == 'capsules':
            r_channel = r
    meshes = dataclasses.replace(scene, planes=[], meshes=[plane_mesh(p) for p in scene.planes])
    ik = RoboturbIK(scene=meshes)
    ik.solve(poses[:5], rows['t'][:5], q0, layer=1)
    r_mesh, s = best_of(lambda: ik.solve(poses, rows['t'], q0, layer=1))
    r_planes = RoboturbIK(scene=scene).solve(poses, rows['t'], q0, layer=1)
    faces = sum(len(m.faces) for m in meshes.meshes)
    print(f'layer 1, the planes as meshes ({faces} faces, {len(ik.points)} watched: capsules '
          f'slide): {s * 1e3:6.1f} ms, held {100 * np.mean(r_mesh.active[:, 0] >= 0):.1f} %, '
          f'joints within {np.abs(r_mesh.q - r_planes.q).max():.2e} of the planes\'')
    model = roboturb_model()
    caps = arm_volumes(model)
    for cell in (channel, scene):
        _, s = best_of(lambda: coal_link_clearances(model, caps, cell, r.q), 3)
        print(f'coal check: {len(caps)} capsules x {len(cell.obstacles)} walls '
              f'({", ".join(type(w).__name__ for w in cell.obstacles)}): '
              f'{s / len(r.q) * 1e6:.0f} us per sample')
    x, y = np.meshgrid(np.linspace(-0.5, 0.5, 41), np.linspace(-0.5, 0.5, 41))
    V = np.stack([x, y, 0.2 + 0.05 * np.sin(3 * x)], -1).reshape(-1, 3)
    corners = [i * 41 + j for i in range(40) for j in range(40)]
    F = np.array([[a, a + 41, a + 1] for a in corners]
                 + [[a + 1, a + 41, a + 42] for a in corners])
    mesh = Mesh('sheet', '', V, F)
    A = np.random.default_rng(0).uniform(-0.3, 0.3, (100, 3))
    _, s = best_of(lambda: clearance(A, A + 0.1, 0.02, mesh), 3)
    print(f'own capsule-to-mesh distance: {len(F)} faces: {s / len(A) * 1e3:.2f} ms per capsule '
          f'({s / len(A) / len(F) * 1e9:.0f} ns per face)')
    s, s_loop = compiled_mesh_distance(mesh, A, A + 0.1)
    print(f'compiled (distance_kernel, through the tree): {s * 1e6:.1f} us per segment from '
          f'Python, {s_loop * 1e6:.2f} us in a compiled loop')
    caps = [c for c in arm_volumes(model) if c.link in channel.links]
    A, B = capsule_segments(model, caps, r_channel.q)
    blade = next(w for w in channel.obstacles if isinstance(w, Mesh))
    _, s_loop = compiled_mesh_distance(blade, A.reshape(-1, 3), B.reshape(-1, 3))
    print(f"layer 1's {A.shape[0] * A.shape[1]} capsule segments to {blade.name!r} "
          f'({len(blade.faces)} faces) in a compiled loop: {s_loop * 1e6:.2f} us per segment')


if __name__ == '__main__':
    main()
