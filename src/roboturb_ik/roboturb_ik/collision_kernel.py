"""The collision chain's geometry, compiled (numba; seed 001, §4.4, §7.1, eq. 4.22): the
monitored points' distances to the walls, the arm's self-motion (which points the redundancy
can move), the chain's base frame on a wall and its closure on a point.

The points and walls travel as ``solver.walls`` (:class:`structs.Walls`): body indices
(P,), offsets (P, 3), second ends (P, 3) and radii (P,) of the watched points; per wall its
kind, normal (a cylinder's axis), n . point (a cylinder's radius), a point (on a cylinder's
axis) and its root in the meshes' tree. A watched point is a point of a body or, where it
slides (``slides[p]``: a capsule's segment in a scene with posts or meshes), the point of its
segment nearest each wall (distance_kernel.segment_distance). A pair's distance is its
clearance: less the point's radius.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from roboturb_description.distance_kernel import segment_distance
from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import rxyz_angles_into, wall_distance
from roboturb_description.scene import BAND, PLANE

from .network_kernel import _body_mul44, _inv_mul44, serial_body_poses
from .structs import WALLS_FIELDS

# structs.Walls' arrays as a named tuple, for the code that reads them per (point, wall) pair:
# each field read of the structref takes and drops a reference (two atomic operations), which
# cost 8 % of a layer among planes; the tuple is unpacked once per call.
WallArrays = namedtuple('WallArrays', WALLS_FIELDS)


@njit(cache=True, inline='always')
def arrays_of(walls):
    """The :class:`WallArrays` of a structs.Walls."""
    return WallArrays(walls.body, walls.xyz, walls.xyz_b, walls.slides, walls.radius,
                      walls.kind, walls.normals, walls.offsets, walls.centres, walls.root,
                      walls.tree, walls.distmin)


@njit(cache=True, inline='always')
def copy44(A, out):
    """Out = A (4, 4), element by element."""
    for r in range(4):
        for c in range(4):
            out[r, c] = A[r, c]


@inner
def _pair_point(B, a, walls, p, w, x, n):
    """Watched point p's distance to wall w at body poses B (its radius not taken off): into x
    (3,) the point (a sliding point: its segment's point nearest the wall), into n (3,) the
    wall's normal at its closest point; returns (distance, s), the point at xyz + s (xyz_b -
    xyz) in its body's frame. ``a``: the :class:`WallArrays` of ``walls`` (structs.Walls).
    """
    kind = a.kind[w]
    if a.slides[p] == 0 and (kind == PLANE or kind == BAND):
        _point(B, a, p, x)
        return wall_distance(kind, a.normals[w], a.offsets[w], a.centres[w], x, n), 0.0
    return _segment_pair(B, walls, p, w, x, n)


@inner
def _segment_pair(B, walls, p, w, x, n):
    """:func:`_pair_point` of a sliding point, or of any point and a post or a mesh (compiled
    once; ``walls`` a structs.Walls, one reference).
    """
    a = arrays_of(walls)
    ends = np.empty((2, 3))
    _ends(B, a, p, ends)
    wall = (a.kind[w], a.normals[w], a.offsets[w], a.centres[w], a.root[w])
    return segment_distance(wall, a.tree, ends[0], ends[1], x, n)


@njit(cache=True, inline='always')
def follows(walls, p, w):
    """Whether a chain holding point p at wall w must be moved after each step: the wall is
    curved (its tangent plane changes) or the point slides along its segment.
    """
    return walls.kind[w] != PLANE or walls.slides[p] == 1


@kernel
def distances(B, walls, out):
    """Signed clearances (P, W) of the watched points to the walls (structs.Walls) at body
    poses B: each point's distance less its radius.
    """
    x, n = np.empty(3), np.empty(3)
    a = arrays_of(walls)
    for p in range(a.body.shape[0]):
        for w in range(a.kind.shape[0]):
            out[p, w] = _pair_point(B, a, walls, p, w, x, n)[0] - a.radius[p]


@njit(cache=True, inline='always')
def wall_normal_at(B, walls, p, w, n):
    """Into n (3,): wall w's normal at its point closest to watched point p (body poses B);
    returns where p is on its segment (s, 0 for a point).
    """
    x = np.empty(3)
    return _pair_point(B, arrays_of(walls), walls, p, w, x, n)[1]


@njit(cache=True, inline='always')
def _point(B, walls, p, out):
    """Watched point p's position (3,) at body poses B (a sliding point's first end)."""
    T, x = B[walls.body[p]], walls.xyz[p]
    for r in range(3):
        out[r] = T[r, 0] * x[0] + T[r, 1] * x[1] + T[r, 2] * x[2] + T[r, 3]


@njit(cache=True, inline='always')
def _task(R0, T, e):
    """The tool task (6,): T's position and its rotation from R0 (the skew part of R0^T R)."""
    for r in range(3):
        e[r] = T[r, 3]
    d = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            d[r, c] = R0[0, r] * T[0, c] + R0[1, r] * T[1, c] + R0[2, r] * T[2, c]
    e[3] = 0.5 * (d[2, 1] - d[1, 2])
    e[4] = 0.5 * (d[0, 2] - d[2, 0])
    e[5] = 0.5 * (d[1, 0] - d[0, 1])


@kernel
def self_motion(q, solver, net, out):
    """Velocities (P, 2, 3) of the watched points' two ends (a point's twice) along the arm's
    self-motion (the null space of the 6 x 7 tool Jacobian), per unit rail velocity: forward
    differences of h = 1e-6 at the robot joints q[:7]; net: the trajectory circuit's tool
    (end[0], T_end[0]). A point at s along a segment moves at (1 - s) out[p, 0] + s out[p, 1].
    """
    h = 1e-6
    robot, walls = solver.robot, arrays_of(solver.walls)
    P = walls.body.shape[0]
    B = np.empty((robot.kind.shape[0] + 1, 4, 4))
    T0, T = np.empty((4, 4)), np.empty((4, 4))
    e0, e, x0, x = np.empty(6), np.empty(6), np.empty((P, 2, 3)), np.empty((2, 3))
    J, Jp = np.empty((6, 7)), np.empty((P, 2, 3, 7))
    qk = np.empty(7)
    for k in range(-1, 7):
        for j in range(7):
            qk[j] = q[j]
        if k >= 0:
            qk[k] += h
        serial_body_poses(qk, robot, B)
        _body_mul44(B, net.end[0], net.T_end[0], T)
        if k < 0:
            copy44(T, T0)
            _task(T0, T0, e0)
            for p in range(P):
                _ends(B, walls, p, x0[p])
            continue
        _task(T0, T, e)
        for r in range(6):
            J[r, k] = (e[r] - e0[r]) / h
        for p in range(P):
            _ends(B, walls, p, x)
            for end in range(2):
                for r in range(3):
                    Jp[p, end, r, k] = (x[end, r] - x0[p, end, r]) / h
    null = np.linalg.svd(J)[2][6].copy()
    if abs(null[0]) > 1e-9:
        null /= null[0]
    for p in range(P):
        for end in range(2):
            for r in range(3):
                s = 0.0
                for k in range(7):
                    s += Jp[p, end, r, k] * null[k]
                out[p, end, r] = s


@njit(cache=True, inline='always')
def _ends(B, walls, p, out):
    """Watched point p's two ends (2, 3) at body poses B (a point's twice)."""
    T, a, b = B[walls.body[p]], walls.xyz[p], walls.xyz_b[p]
    for r in range(3):
        out[0, r] = T[r, 0] * a[0] + T[r, 1] * a[1] + T[r, 2] * a[2] + T[r, 3]
        out[1, r] = T[r, 0] * b[0] + T[r, 1] * b[1] + T[r, 2] * b[2] + T[r, 3]


@kernel
def is_fixed(p, q, mode, solver, net):
    """Whether the self-motion leaves watched point p where it is (both ends of a segment: a
    point of the spherical wrist or the torch, fixed by the torch pose), found at q once per
    path (mode.fixed).
    """
    if mode.fixed[p] < 0:
        v = np.empty((solver.walls.body.shape[0], 2, 3))
        self_motion(q, solver, net, v)
        speed = 0.0
        for end in range(2):
            speed = max(speed, math.sqrt(v[p, end, 0] ** 2 + v[p, end, 1] ** 2
                                         + v[p, end, 2] ** 2))
        mode.fixed[p] = 1 if speed < 1e-6 else 0
    return mode.fixed[p] == 1


@kernel
def plane_frame(c, n, R_point, T):
    """Into T (4, 4): the collision chain's base at c (3,) with z = n (3,) and x in the plane,
    chosen among the point frame's axes R_point (3, 3) (either sign, projected) so that the
    point frame's XYZ angles in it keep |cos ry| largest (far from ry = +-pi/2, eq. 6.15).
    """
    best = -1.0
    x = np.empty(3)
    for k in range(3):
        for sgn in (1.0, -1.0):
            vn = sgn * (R_point[0, k] * n[0] + R_point[1, k] * n[1] + R_point[2, k] * n[2])
            for r in range(3):
                x[r] = sgn * R_point[r, k] - vn * n[r]
            norm = math.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2)
            if norm < 1e-6:
                continue
            for r in range(3):
                x[r] /= norm
            # ry of R^T R_point, R = [x, n x x, n]: asin of row 0 (x) . column 2
            s = x[0] * R_point[0, 2] + x[1] * R_point[1, 2] + x[2] * R_point[2, 2]
            cy = math.cos(math.asin(max(-1.0, min(1.0, s))))
            if cy > best:
                best = cy
                T[0, 0], T[1, 0], T[2, 0] = x[0], x[1], x[2]
                T[0, 1] = n[1] * x[2] - n[2] * x[1]
                T[1, 1] = n[2] * x[0] - n[0] * x[2]
                T[2, 1] = n[0] * x[1] - n[1] * x[0]
                T[0, 2], T[1, 2], T[2, 2] = n[0], n[1], n[2]
    for r in range(3):
        T[r, 3] = c[r]
        T[3, r] = 0.0
    T[3, 3] = 1.0


@kernel
def set_collision(state, p, w, solver, net_c):
    """Circuit 2 becomes the 3P3R collision chain from wall w's point closest to watched
    point p to that point (eq. 4.22; a sliding point: its segment's point nearest the wall, so
    the chain's end is there on the link), closed at the state: its base (plane_frame, on the
    wall's tangent plane there), end body and end frame into net_c's slot 1, its joints into
    q[13:19]; p_z (q[15]) is the point's distance to that tangent plane.
    """
    set_chain(state[0], state[1], (p, w), solver.walls, net_c, (np.int64(1), np.int64(13)))


@inner
def set_chain(q, B, pair, walls, net, at):
    """:func:`set_collision` for any circuit: the collision chain of pair = (p, w) at body poses
    B into slot at[0] of ``net`` and its joints into q[at[1]:at[1] + 6] (circuit 3 of the
    two-pair network: slot 2, q[19:25]).
    """
    p, w = pair
    slot, off = at
    n, x, c = np.empty(3), np.empty(3), np.empty(3)
    d, s = _pair_point(B, arrays_of(walls), walls, p, w, x, n)
    walls = arrays_of(walls)
    T_end, Tr = np.empty((4, 4)), np.empty((4, 4))
    for r in range(4):
        for k in range(4):
            Tr[r, k] = 1.0 if r == k else 0.0
    for r in range(3):
        Tr[r, 3] = walls.xyz[p, r] + s * (walls.xyz_b[p, r] - walls.xyz[p, r])
    _body_mul44(B, walls.body[p], Tr, T_end)
    for r in range(3):
        c[r] = T_end[r, 3] - d * n[r]
    plane_frame(c, n, T_end, net.T_base[slot])
    net.end[slot] = walls.body[p]
    copy44(Tr, net.T_end[slot])
    T = np.empty((4, 4))
    _inv_mul44(net.T_base[slot], T_end, T)
    for r in range(3):
        q[off + r] = T[r, 3]
    rxyz_angles_into(T, q, off + 3)
