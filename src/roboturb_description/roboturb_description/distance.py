"""Clearance of capsules (the arm's volumes) to the cell's obstacles: the signed distance, the
closest points and the normal (ARCHITECTURE.md, scene v3). numpy, no ROS.

A capsule is a segment A-B and a radius r; its clearance to an obstacle is the segment's signed
distance minus r, positive on the obstacle's free side. Planes and cylinders are solved in
closed form (the distance to a plane is affine along the segment, the distance to a cylinder's
axis convex: each has its extreme at an end or at one interior point); a mesh exactly, pair by
pair (segment ends against each face, the segment against each face's edges, and the segment
crossing a face).

Shapes: A, B (K, 3) m, r (K,) m. Every function returns a :class:`Clearance` of K entries.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .scene import Cylinder, Mesh, Plane, Scene

EPS = 1e-15


class Clearance(NamedTuple):
    """distance (K,) m: the capsule's surface to the obstacle, negative when it is inside;
    on_segment (K, 3): the closest point of the capsule's segment; on_obstacle (K, 3): the
    closest point of the obstacle's surface; normal (K, 3): unit, at on_obstacle towards the
    free side (the direction that increases the distance).
    """

    distance: np.ndarray
    on_segment: np.ndarray
    on_obstacle: np.ndarray
    normal: np.ndarray


def _rows(A, B, r):
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    return A, B, np.broadcast_to(np.asarray(r, dtype=float), (len(A),))


def plane_clearance(A, B, r, plane: Plane) -> Clearance:
    """Capsules to a plane: the nearer end (a tie keeps A), d = n . (x - p0) - r."""
    A, B, r = _rows(A, B, r)
    n = plane.normal
    dA, dB = (A - plane.point) @ n, (B - plane.point) @ n
    x = np.where((dB < dA)[:, None], B, A)
    d = np.minimum(dA, dB)
    return Clearance(d - r, x, x - d[:, None] * n, np.broadcast_to(n, A.shape).copy())


def _perpendicular(u: np.ndarray) -> np.ndarray:
    w = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    return w / np.linalg.norm(w)


def cylinder_clearance(A, B, r, cylinder: Cylinder) -> Clearance:
    """Capsules to a cylinder's surface. Free inside: the end farther from the axis
    (d = R - rho - r); free outside: the segment's nearest point to the axis (d = rho - R - r).
    """
    A, B, r = _rows(A, B, r)
    u, c, R = cylinder.axis, cylinder.point, cylinder.radius

    def radial(x):
        v = x - c
        return v - (v @ u)[:, None] * u

    wA, wB = radial(A), radial(B)
    if cylinder.free == 'inside':
        far = np.linalg.norm(wB, axis=1) > np.linalg.norm(wA, axis=1)
        x, w = np.where(far[:, None], B, A), np.where(far[:, None], wB, wA)
    else:
        dw = wB - wA
        s = np.clip(-np.sum(wA * dw, axis=1) / np.maximum(np.sum(dw * dw, axis=1), EPS), 0, 1)
        x, w = A + s[:, None] * (B - A), wA + s[:, None] * dw
    rho = np.linalg.norm(w, axis=1)
    e = np.where((rho > EPS)[:, None], w / np.maximum(rho, EPS)[:, None], _perpendicular(u))
    on = x - w + R * e
    if cylinder.free == 'inside':
        return Clearance(R - rho - r, x, on, -e)
    return Clearance(rho - R - r, x, on, e)


def _point_triangle(P, T):
    """Closest points of triangles T (F, 3, 3) to points P (F, 3): the projection when it falls
    inside, otherwise the nearest of the three edges. Returns (F, 3).
    """
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    n = np.cross(b - a, c - a)
    n2 = np.sum(n * n, axis=1)
    proj = P - (np.sum((P - a) * n, axis=1) / n2)[:, None] * n
    inside = np.ones(len(P), dtype=bool)
    for p, q in ((a, b), (b, c), (c, a)):
        inside &= np.sum(np.cross(q - p, proj - p) * n, axis=1) >= 0
    best, best_d = proj, np.where(inside, 0.0, np.inf) + np.sum((P - proj) ** 2, axis=1)
    for p, q in ((a, b), (b, c), (c, a)):
        e = q - p
        t = np.clip(np.sum((P - p) * e, axis=1) / np.sum(e * e, axis=1), 0.0, 1.0)
        x = p + t[:, None] * e
        d = np.sum((P - x) ** 2, axis=1)
        better = d < best_d
        best, best_d = np.where(better[:, None], x, best), np.where(better, d, best_d)
    return best


def _segment_segment(P0, P1, Q0, Q1):
    """Closest points of segments P0-P1 and Q0-Q1 (F, 3) each (Ericson, Real-Time Collision
    Detection, 5.1.9). Returns (on P, on Q), (F, 3) each.
    """
    d1, d2, w = P1 - P0, Q1 - Q0, P0 - Q0
    a, e = np.sum(d1 * d1, axis=1), np.sum(d2 * d2, axis=1)
    b, c, f = np.sum(d1 * d2, axis=1), np.sum(d1 * w, axis=1), np.sum(d2 * w, axis=1)
    denom = a * e - b * b
    s = np.where(denom > EPS * np.maximum(a * e, EPS),
                 np.clip((b * f - c * e) / np.where(denom > 0, denom, 1.0), 0, 1), 0.0)
    t = (b * s + f) / np.maximum(e, EPS)
    s = np.where(t < 0, np.clip(-c / np.maximum(a, EPS), 0, 1), s)
    s = np.where(t > 1, np.clip((b - c) / np.maximum(a, EPS), 0, 1), s)
    t = np.clip(t, 0, 1)
    return P0 + s[:, None] * d1, Q0 + t[:, None] * d2


def _segment_crossings(A, B, T):
    """Where segment A-B (3,) crosses triangles T (F, 3, 3): (hit (F,), point (F, 3))."""
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    n = np.cross(b - a, c - a)
    sa, sb = np.sum((A - a) * n, axis=1), np.sum((B - a) * n, axis=1)
    hit = sa * sb <= 0
    t = np.where(sa != sb, sa / np.where(sa != sb, sa - sb, 1.0), 0.0)
    X = A + t[:, None] * (B - A)
    for p, q in ((a, b), (b, c), (c, a)):
        hit &= np.sum(np.cross(q - p, X - p) * n, axis=1) >= 0
    return hit & np.any(n != 0, axis=1), X


def _segment_mesh(A, B, T, normals):
    """Signed distance, closest points and normal of segment A-B (3,) to triangles T."""
    F = len(T)
    candidates = []
    for end in (A, B):
        P = np.broadcast_to(end, (F, 3))
        candidates.append((P, _point_triangle(P, T)))
    for i, j in ((0, 1), (1, 2), (2, 0)):
        candidates.append(_segment_segment(np.broadcast_to(A, (F, 3)),
                                           np.broadcast_to(B, (F, 3)), T[:, i], T[:, j]))
    on_seg = np.stack([p for p, _ in candidates])            # (5, F, 3)
    on_obs = np.stack([q for _, q in candidates])
    d2 = np.sum((on_seg - on_obs) ** 2, axis=2)
    hit, X = _segment_crossings(A, B, T)
    if np.any(hit):
        f = int(np.flatnonzero(hit)[0])
        return -0.0, X[f], X[f], normals[f]
    k, f = np.unravel_index(int(np.argmin(d2)), d2.shape)
    p, q = on_seg[k, f], on_obs[k, f]
    dist = float(np.sqrt(d2[k, f]))
    side = float((p - q) @ normals[f])
    if dist > EPS:
        return (dist if side >= 0 else -dist), p, q, (p - q) / dist * np.sign(side or 1.0)
    return 0.0, p, q, normals[f]


def mesh_clearance(A, B, r, mesh: Mesh) -> Clearance:
    """Capsules to a triangle mesh; a segment that crosses a face counts as inside (distance
    -r, its depth not resolved further), one behind the faces' normals as negative.
    """
    A, B, r = _rows(A, B, r)
    T, normals = mesh.triangles, mesh.normals
    out = [_segment_mesh(a, b, T, normals) for a, b in zip(A, B)]
    d = np.array([o[0] for o in out])
    return Clearance(d - r, np.array([o[1] for o in out]), np.array([o[2] for o in out]),
                     np.array([o[3] for o in out]))


def clearance(A, B, r, obstacle) -> Clearance:
    """Capsules A-B, r to one obstacle of a scene (a Plane, Cylinder or Mesh)."""
    if isinstance(obstacle, Plane):
        return plane_clearance(A, B, r, obstacle)
    if isinstance(obstacle, Cylinder):
        return cylinder_clearance(A, B, r, obstacle)
    if isinstance(obstacle, Mesh):
        return mesh_clearance(A, B, r, obstacle)
    raise TypeError(f'no clearance to {type(obstacle).__name__}')


def clearance_table(scene: Scene, A, B, r) -> np.ndarray:
    """(K, O) clearance (m) of each capsule to each obstacle of ``scene.obstacles``."""
    A, B, r = _rows(A, B, r)
    return np.stack([clearance(A, B, r, o).distance for o in scene.obstacles], axis=1) \
        if scene.obstacles else np.zeros((len(A), 0))
