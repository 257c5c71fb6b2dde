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


def _dot(u, v):
    """Row-wise dot products of (..., 3) arrays (a sum over a last axis of 3 is slow)."""
    return u[..., 0] * v[..., 0] + u[..., 1] * v[..., 1] + u[..., 2] * v[..., 2]


def _point_triangle(P, T):
    """Closest points of triangles T (..., 3, 3) to points P (..., 3): the projection when it
    falls inside, otherwise the nearest of the three edges. Returns (..., 3).
    """
    a, b, c = T[..., 0, :], T[..., 1, :], T[..., 2, :]
    n = np.cross(b - a, c - a)
    proj = P - (_dot(P - a, n) / _dot(n, n))[..., None] * n
    inside = np.ones(proj.shape[:-1], dtype=bool)
    for p, q in ((a, b), (b, c), (c, a)):
        inside &= _dot(np.cross(q - p, proj - p), n) >= 0
    best, best_d = proj, np.where(inside, 0.0, np.inf) + _dot(P - proj, P - proj)
    for p, q in ((a, b), (b, c), (c, a)):
        e = q - p
        t = np.clip(_dot(P - p, e) / _dot(e, e), 0.0, 1.0)
        x = p + t[..., None] * e
        d = _dot(P - x, P - x)
        better = d < best_d
        best, best_d = np.where(better[..., None], x, best), np.where(better, d, best_d)
    return best


def _segment_segment(P0, P1, Q0, Q1):
    """Closest points of segments P0-P1 and Q0-Q1 (..., 3) each (Ericson, Real-Time Collision
    Detection, 5.1.9). Returns (on P, on Q), (..., 3) each.
    """
    d1, d2, w = P1 - P0, Q1 - Q0, P0 - Q0
    a, e = _dot(d1, d1), _dot(d2, d2)
    b, c, f = _dot(d1, d2), _dot(d1, w), _dot(d2, w)
    denom = a * e - b * b
    s = np.where(denom > EPS * np.maximum(a * e, EPS),
                 np.clip((b * f - c * e) / np.where(denom > 0, denom, 1.0), 0, 1), 0.0)
    t = (b * s + f) / np.maximum(e, EPS)
    s = np.where(t < 0, np.clip(-c / np.maximum(a, EPS), 0, 1), s)
    s = np.where(t > 1, np.clip((b - c) / np.maximum(a, EPS), 0, 1), s)
    t = np.clip(t, 0, 1)
    return P0 + s[..., None] * d1, Q0 + t[..., None] * d2


def _segment_crossings(A, B, T):
    """Where segments A-B (..., 3) cross triangles T (..., 3, 3): (hit (...), point (..., 3))."""
    a, b, c = T[..., 0, :], T[..., 1, :], T[..., 2, :]
    n = np.cross(b - a, c - a)
    sa, sb = _dot(A - a, n), _dot(B - a, n)
    hit = sa * sb <= 0
    t = np.where(sa != sb, sa / np.where(sa != sb, sa - sb, 1.0), 0.0)
    X = A + t[..., None] * (B - A)
    for p, q in ((a, b), (b, c), (c, a)):
        hit &= _dot(np.cross(q - p, X - p), n) >= 0
    return hit & np.any(n != 0, axis=-1), X


def _segments_mesh(A, B, T, normals):
    """Signed distance (S,), closest points on the segments and on the mesh (S, 3) and the
    normal (S, 3) of segments A-B (S, 3) to triangles T (F, 3, 3), every pair at once.
    """
    S, F = len(A), len(T)
    A3, B3 = np.broadcast_to(A[:, None], (S, F, 3)), np.broadcast_to(B[:, None], (S, F, 3))
    Tb = np.broadcast_to(T, (S, F, 3, 3))
    candidates = [(P, _point_triangle(P, Tb)) for P in (A3, B3)]
    for i, j in ((0, 1), (1, 2), (2, 0)):
        candidates.append(_segment_segment(A3, B3, Tb[..., i, :], Tb[..., j, :]))
    on_seg = np.stack([p for p, _ in candidates], axis=1)          # (S, 5, F, 3)
    on_obs = np.stack([q for _, q in candidates], axis=1)
    d2 = _dot(on_seg - on_obs, on_seg - on_obs).reshape(S, -1)      # (S, 5 F)
    kf = np.argmin(d2, axis=1)
    k, f = np.unravel_index(kf, (5, F))
    rows = np.arange(S)
    p, q = on_seg[rows, k, f], on_obs[rows, k, f]
    dist = np.sqrt(d2[rows, kf])
    side = _dot(p - q, normals[f])
    sign = np.where(side >= 0, 1.0, -1.0)
    n = np.where((dist > EPS)[:, None], (p - q) / np.maximum(dist, EPS)[:, None]
                 * np.where(side == 0, 1.0, np.sign(side))[:, None], normals[f])
    d = np.where(dist > EPS, sign * dist, 0.0)
    hit, X = _segment_crossings(A3, B3, Tb)
    crossed = hit.any(axis=1)
    first = np.argmax(hit, axis=1)
    Xc = X[rows, first]
    d = np.where(crossed, -0.0, d)
    p = np.where(crossed[:, None], Xc, p)
    q = np.where(crossed[:, None], Xc, q)
    n = np.where(crossed[:, None], normals[first], n)
    return d, p, q, n


PAIRS_AT_ONCE = 1 << 16           # segment-face pairs measured in one numpy pass (memory)


def mesh_clearance(A, B, r, mesh: Mesh) -> Clearance:
    """Capsules to a triangle mesh; a segment that crosses a face counts as inside (distance
    -r, its depth not resolved further), one behind the faces' normals as negative.
    """
    A, B, r = _rows(A, B, r)
    T, normals = mesh.triangles, mesh.normals
    step = max(1, PAIRS_AT_ONCE // len(T))
    parts = [_segments_mesh(A[i:i + step], B[i:i + step], T, normals)
             for i in range(0, len(A), step)]
    d, p, q, n = (np.concatenate([part[k] for part in parts]) for k in range(4))
    return Clearance(d - r, p, q, n)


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
