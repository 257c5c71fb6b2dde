"""A segment's signed distance to one obstacle, compiled (numba): the twin of
:mod:`roboturb_description.distance` for the IK's collision chains and the driver's guard
(ARCHITECTURE.md, scene v3; seed 001 §4.4). No ROS.

A wall travels as ``wall = (kind, u, offset, c, root)`` (:func:`scene.wall_arrays`,
:func:`mesh_tree.wall_tree`): a plane (unit normal u to the free side, offset = u . a point of
it), a band (a cylinder the arm is inside: unit axis u through c, radius offset), a post (a
cylinder the arm is outside of, the same fields) or a mesh (its root node in the
:class:`mesh_tree.Tree`). The distance is the closest point's, positive on the free side; a
segment that crosses a mesh's face is at 0 (its depth is not resolved further), as in
distance.py. Planes and cylinders in closed form; a mesh through its tree, nearer nodes first:
the distance between a node's box and the boxes of the segment's pieces bounds the segment's
distance to the node's triangles from below (a node no nearer than the best so far is
skipped), and a leaf's triangles are measured exactly
(the segment's ends against the face, the segment against its edges, the segment through it).

The vector helpers work on 3-tuples (no allocation) and are compiled on their own (``inner``),
not inlined by numba: LLVM inlines them where they are linked, and numba's own inlining of
many small calls costs seconds of its front end per caller.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import inner, kernel
from .kernels import wall_distance
from .scene import BAND, MESH, POST

EPS = 1e-15
STACK = 64                      # nodes pending at most (a median split: depth ~ log2(F / 4))


@inner
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@inner
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@inner
def _along(a, s, d):
    """A + s d (3-tuples)."""
    return (a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2])


@inner
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@inner
def _clamp01(x):
    return min(1.0, max(0.0, x))


@inner
def _point_triangle(p, a, b, c):
    """The closest point of triangle a, b, c to p (Ericson, 5.1.5), 3-tuples: the Voronoi
    region of p among the three vertices, the three edges and the face, told by the six dot
    products of the edges ab, ac with p-a, p-b, p-c.
    """
    ab, ac = _sub(b, a), _sub(c, a)
    ap, bp, cp = _sub(p, a), _sub(p, b), _sub(p, c)
    d1, d2 = _dot(ab, ap), _dot(ac, ap)
    d3, d4 = _dot(ab, bp), _dot(ac, bp)
    d5, d6 = _dot(ab, cp), _dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    if d1 <= 0.0 and d2 <= 0.0:
        return a
    if d3 >= 0.0 and d4 <= d3:
        return b
    if d6 >= 0.0 and d5 <= d6:
        return c
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        return _along(a, d1 / (d1 - d3), ab)
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        return _along(a, d2 / (d2 - d6), ac)
    if va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
        return _along(b, (d4 - d3) / ((d4 - d3) + (d5 - d6)), _sub(c, b))
    den = 1.0 / (va + vb + vc)
    v, w = vb * den, vc * den
    return (a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w,
            a[2] + ab[2] * v + ac[2] * w)


@inner
def _segment_segment(p1, q1, p2, q2):
    """The closest points of segments p1-q1 and p2-q2 (Ericson, 5.1.9), 3-tuples."""
    d1, d2, r = _sub(q1, p1), _sub(q2, p2), _sub(p1, p2)
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    if a <= EPS and e <= EPS:
        return p1, p2
    if a <= EPS:
        return p1, _along(p2, _clamp01(f / e), d2)
    c = _dot(d1, r)
    if e <= EPS:
        return _along(p1, _clamp01(-c / a), d1), p2
    b = _dot(d1, d2)
    den = a * e - b * b
    s = _clamp01((b * f - c * e) / den) if den > EPS * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t, s = 0.0, _clamp01(-c / a)
    elif t > 1.0:
        t, s = 1.0, _clamp01((b - c) / a)
    return _along(p1, s, d1), _along(p2, t, d2)


@inner
def _crossing(p, q, a, b, c):
    """Where segment p-q passes through triangle a, b, c: (True, the point) or (False, p)."""
    n = _cross(_sub(b, a), _sub(c, a))
    sp, sq = _dot(_sub(p, a), n), _dot(_sub(q, a), n)
    if sp * sq > 0.0 or sp == sq:
        return False, p
    x = _along(p, sp / (sp - sq), _sub(q, p))
    for u, v in ((a, b), (b, c), (c, a)):
        if _dot(_cross(_sub(v, u), _sub(x, u)), n) < 0.0:
            return False, p
    return True, x


@inner
def _d2(u, v):
    w = _sub(u, v)
    return _dot(w, w)


@inner
def _segment_triangle(p, q, a, b, c):
    """(squared distance, on the segment, on the triangle, crossed) of segment p-q and
    triangle a, b, c: the segment's ends against the face, the segment against the edges.
    """
    hit, x = _crossing(p, q, a, b, c)
    if hit:
        return 0.0, x, x, True
    on_t = _point_triangle(p, a, b, c)
    best, on_s = _d2(p, on_t), p
    y = _point_triangle(q, a, b, c)
    if _d2(q, y) < best:
        best, on_s, on_t = _d2(q, y), q, y
    for u, v in ((a, b), (b, c), (c, a)):
        s, t = _segment_segment(p, q, u, v)
        if _d2(s, t) < best:
            best, on_s, on_t = _d2(s, t), s, t
    return best, on_s, on_t, False


PIECES = 4                      # the segment's pieces whose boxes bound it near a node


@inner
def _gap2(tree, k, boxes):
    """A lower bound of the squared distance between a segment and node k's box: the least
    squared distance between that box and the boxes (PIECES, 2, 3: lower, upper corner) of
    the segment's equal pieces. Four pieces bound a long segment lying along a sheet nearly as
    tightly as the exact segment-to-box distance, at a fraction of its cost.
    """
    lo, hi = tree.lo[k], tree.hi[k]
    best = np.inf
    for m in range(PIECES):
        g = 0.0
        for r in range(3):
            e = max(lo[r] - boxes[m, 1, r], boxes[m, 0, r] - hi[r], 0.0)
            g += e * e
        best = min(best, g)
    return best


@inner
def _triangle(tri, f):
    """Face f's three corners (3-tuples) of tri (F, 3, 3)."""
    return ((tri[f, 0, 0], tri[f, 0, 1], tri[f, 0, 2]), (tri[f, 1, 0], tri[f, 1, 1], tri[f, 1, 2]),
            (tri[f, 2, 0], tri[f, 2, 1], tri[f, 2, 2]))


@inner
def _mesh_distance(tree, root, p, q, x, n):
    """Segment p-q (3-tuples) to the mesh under node ``root``: the signed distance, x (3,) the
    segment's closest point, n (3,) the unit normal towards the free side (the face's normal
    where the segment touches or crosses it).
    """
    d = _sub(q, p)
    boxes = np.empty((PIECES, 2, 3))
    for m in range(PIECES):
        for r in range(3):
            u, v = p[r] + m / PIECES * d[r], p[r] + (m + 1) / PIECES * d[r]
            boxes[m, 0, r], boxes[m, 1, r] = min(u, v), max(u, v)
    stack, gaps = np.empty(STACK, np.int64), np.empty(STACK)
    stack[0], gaps[0], top = root, 0.0, 1
    best, face, on_s, on_t = np.inf, -1, p, p
    while top > 0:
        top -= 1
        k = stack[top]
        if gaps[top] >= best:
            continue
        left, right = tree.child[k, 0], tree.child[k, 1]
        if left < 0:
            for f in range(tree.start[k], tree.start[k] + tree.count[k]):
                a, b, c = _triangle(tree.tri, f)
                d2, s, t, hit = _segment_triangle(p, q, a, b, c)
                if d2 < best or hit:
                    best, face, on_s, on_t = d2, f, s, t
                if hit:
                    top = 0
                    break
            continue
        g_left, g_right = _gap2(tree, left, boxes), _gap2(tree, right, boxes)
        if g_left < g_right:                  # the nearer child is taken next
            left, right, g_left, g_right = right, left, g_right, g_left
        if g_left < best:
            stack[top], gaps[top] = left, g_left
            top += 1
        if g_right < best:
            stack[top], gaps[top] = right, g_right
            top += 1
    if face < 0:
        return np.inf
    dist = math.sqrt(best)
    w = _sub(on_s, on_t)
    side = _dot(w, (tree.normal[face, 0], tree.normal[face, 1], tree.normal[face, 2]))
    sign = 1.0 if side >= 0.0 else -1.0
    for r in range(3):
        x[r] = on_s[r]
        n[r] = sign * w[r] / dist if dist > EPS else tree.normal[face, r]
    return sign * dist


@inner
def _post(u, radius, c, p, q, x, n):
    """Segment p-q to a post (a cylinder the segment is outside of): its point nearest the
    axis; distance rho - R, n away from the axis.
    """
    u3, c3 = (u[0], u[1], u[2]), (c[0], c[1], c[2])
    wp, wq = _sub(p, c3), _sub(q, c3)
    wp = _along(wp, -_dot(wp, u3), u3)
    wq = _along(wq, -_dot(wq, u3), u3)
    dw = _sub(wq, wp)
    s = _clamp01(-_dot(wp, dw) / max(_dot(dw, dw), EPS))
    for r in range(3):
        x[r] = p[r] + s * (q[r] - p[r])
    # as a band of the same radius: R - rho and the normal towards the axis; a post's free
    # side is the other one
    d = wall_distance(BAND, u, radius, c, x, n)
    for r in range(3):
        n[r] = -n[r]
    return -d


@inner
def segment_distance(wall, tree, a, b, x, n):
    """Signed distance (m) of segment a-b (3,) to ``wall`` (kind, u, offset, c, root), into x
    (3,) the segment's closest point and into n (3,) the unit normal at the wall's closest
    point towards the free side; returns (distance, s) with x = a + s (b - a). A plane: the
    nearer end; a band: the end farther from the axis (a tie keeps a); a post: the point
    nearest the axis; a mesh: by ``tree``.
    """
    kind, u, offset, c, root = wall
    if kind == MESH:
        d = _mesh_distance(tree, root, (a[0], a[1], a[2]), (b[0], b[1], b[2]), x, n)
    elif kind == POST:
        d = _post(u, offset, c, (a[0], a[1], a[2]), (b[0], b[1], b[2]), x, n)
    else:
        d = wall_distance(kind, u, offset, c, a, n)
        na = (n[0], n[1], n[2])
        e = wall_distance(kind, u, offset, c, b, n)
        if e < d:
            for r in range(3):
                x[r] = b[r]
            return e, 1.0
        for r in range(3):
            x[r], n[r] = a[r], na[r]
        return d, 0.0
    ab = _sub((b[0], b[1], b[2]), (a[0], a[1], a[2]))
    L2 = _dot(ab, ab)
    s = _clamp01(((x[0] - a[0]) * ab[0] + (x[1] - a[1]) * ab[1] + (x[2] - a[2]) * ab[2])
                 / L2) if L2 > EPS else 0.0
    return d, s



@kernel
def segment_distance_of(wall, tree, a, b, x, n):
    """:func:`segment_distance` for Python callers (the tests): an ``inner`` kernel has no
    CPython wrapper, which every compiled caller would link in again.
    """
    return segment_distance(wall, tree, a, b, x, n)
