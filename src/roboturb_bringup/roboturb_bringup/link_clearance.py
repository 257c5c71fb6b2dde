"""Clearance of every link volume to every obstacle, computed by coal (the maintained successor
of hpp-fcl) as a check independent of the IK's model of the arm: the capsules of
roboturb_description's volumes placed by the transform tree, against the scene's planes (coal
half-spaces), cylinders (coal cylinders; a band, free inside, has no coal shape and is taken in
closed form) and meshes (coal BVH models). ARCHITECTURE.md, scene v3.
"""

from __future__ import annotations

import numpy as np

from roboturb_description.distance import clearance
from roboturb_description.model import Model
from roboturb_description.scene import Cylinder, Mesh, Plane, Scene
from roboturb_description.volumes import Capsule, arm_volumes, capsule_segments

COAL_CYLINDER_LENGTH = 4.0     # m: an infinite cylinder as a finite one about its axis point
GJK_TOLERANCE = 1e-9           # m: coal's GJK at its default (1e-6) is that far off on cylinders


def _coal_obstacle(obstacle):
    """(geometry, transform) of an obstacle in coal, or None when coal has no such shape."""
    import coal
    if isinstance(obstacle, Plane):
        return (coal.Halfspace(obstacle.normal, float(obstacle.normal @ obstacle.point)),
                coal.Transform3s())
    if isinstance(obstacle, Cylinder):
        if obstacle.free == 'inside':
            return None
        z = obstacle.axis
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        return (coal.Cylinder(obstacle.radius, COAL_CYLINDER_LENGTH),
                coal.Transform3s(np.stack([x, np.cross(z, x), z], 1), obstacle.point))
    if isinstance(obstacle, Mesh):
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(obstacle.faces), len(obstacle.vertices))
        bvh.addVertices(np.asarray(obstacle.vertices, dtype=float))
        bvh.addTriangles(np.asarray(obstacle.faces, dtype=np.int64))
        bvh.endModel()
        return bvh, coal.Transform3s()
    raise TypeError(f'no coal shape for {type(obstacle).__name__}')


def _coal_capsule_frames(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coal's capsule lies along its local z, centred: the rotations (m, 3, 3) and centres
    (m, 3) of segments A-B (m, 3) (a point's z is the base's).
    """
    d = B - A
    L = np.linalg.norm(d, axis=1)
    z = np.where(L[:, None] > 0, d / np.where(L > 0, L, 1.0)[:, None], [0.0, 0.0, 1.0])
    helper = np.where(np.abs(z[:, 1:2]) < 0.9, [0.0, 1.0, 0.0], [1.0, 0.0, 0.0])
    x = np.cross(z, helper)
    x /= np.linalg.norm(x, axis=1)[:, None]
    return np.stack([x, np.cross(z, x), z], axis=2), 0.5 * (A + B)


def coal_link_clearances(model: Model, capsules: list[Capsule], scene: Scene, Q: np.ndarray
                         ) -> np.ndarray:
    """(m, K, O) clearance (m) of capsule k to obstacle o of ``scene.obstacles`` at each joint
    sample Q (m, n), by coal where it has the shape (closed form for a free-inside cylinder).
    """
    import coal
    A, B = capsule_segments(model, capsules, Q)
    obstacles = scene.obstacles
    out = np.empty((len(A), len(capsules), len(obstacles)))
    request = coal.DistanceRequest()
    request.gjk_tolerance = GJK_TOLERANCE
    shapes = [coal.Capsule(c.radius, c.length) for c in capsules]
    for o, obstacle in enumerate(obstacles):
        coal_shape = _coal_obstacle(obstacle)
        for k, cap in enumerate(capsules):
            if coal_shape is None:
                out[:, k, o] = clearance(A[:, k], B[:, k], cap.radius, obstacle).distance
                continue
            R, c = _coal_capsule_frames(A[:, k], B[:, k])
            for i in range(len(A)):
                out[i, k, o] = coal.distance(shapes[k], coal.Transform3s(R[i], c[i]),
                                             *coal_shape, request, coal.DistanceResult())
    return out


def own_link_clearances(model: Model, capsules: list[Capsule], scene: Scene, Q: np.ndarray
                        ) -> np.ndarray:
    """The same table by the compiled distance the IK and the driver's guard measure with
    (:func:`roboturb_description.distance_kernel.segment_distance`), less each capsule's radius.
    """
    from roboturb_description.distance_kernel import segment_distance_of
    from roboturb_description.mesh_tree import wall_tree
    from roboturb_description.scene import wall_arrays
    A, B = capsule_segments(model, capsules, Q)
    obstacles = scene.obstacles
    out = np.empty((len(A), len(capsules), len(obstacles)))
    if not obstacles:
        return out
    kind, u, offset, c = wall_arrays(obstacles)
    root, tree = wall_tree(obstacles)
    x, n = np.empty(3), np.empty(3)
    for o in range(len(obstacles)):
        wall = (kind[o], u[o], offset[o], c[o], root[o])
        for k, cap in enumerate(capsules):
            for i in range(len(A)):
                out[i, k, o] = (segment_distance_of(wall, tree, A[i, k], B[i, k], x, n)[0]
                                - cap.radius)
    return out


def link_clearance_report(out, scene: Scene, paths: dict) -> dict:
    """The report's section: for each path (name -> (t (m,), Q (m, n))) the smallest clearance
    of every capsule to every obstacle by coal, the largest disagreement with the own distance,
    and ``link_clearance.png`` (each capsule's smallest clearance over time, Distmin dashed).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from roboturb_description.model import roboturb_model
    from roboturb_msgs_py.figure_files import write_figure_png
    model = roboturb_model()
    caps = arm_volumes(model)
    names = [o.name for o in scene.obstacles]
    summary: dict = {'unit': 'm, capsule surface to obstacle (negative: inside)',
                     'by': 'coal ' + __import__('coal').__version__,
                     'watched_by_the_ik': 'the monitored points and every link capsule the '
                     'scene names: ' + ('its point nearest each wall, sliding along it (a post '
                                        'or a mesh is in the scene)' if scene.slides else
                                        'both its ends (planes and bands)')}
    fig, axs = plt.subplots(len(paths), 1, figsize=(10, 3.2 * len(paths)), squeeze=False)
    worst = 0.0
    for ax, (path, (t, Q)) in zip(axs[:, 0], paths.items()):
        theirs = coal_link_clearances(model, caps, scene, Q)
        worst = max(worst, float(np.abs(theirs - own_link_clearances(model, caps, scene, Q))
                                 .max(initial=0.0)))
        summary[path] = {c.name: {o: float(theirs[:, k, j].min()) for j, o in enumerate(names)}
                         for k, c in enumerate(caps)}
        for k, c in enumerate(caps):
            ax.plot(t, theirs[:, k].min(axis=1, initial=np.inf), lw=0.8, label=c.name)
        ax.axhline(scene.distmin, color='k', ls='--', lw=0.8, label='Distmin')
        ax.set_title(f'{path}: each link capsule to the nearest obstacle ({", ".join(names)})',
                     fontsize=9)
        ax.set_ylabel('clearance (m)')
        ax.set_xlabel('t (s)')
        ax.set_ylim(-0.05, 0.3)
    axs[0, 0].legend(fontsize=7, ncol=5)
    fig.tight_layout()
    write_figure_png(fig, out / 'link_clearance.png', dpi=110)
    summary['coal_vs_own_max_difference_m'] = worst
    return summary
