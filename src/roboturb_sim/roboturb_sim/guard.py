"""The driver's guard (ARCHITECTURE.md v3, "The driver's guard"; seed 001 §4.4, §7.3).

The driver checks what it is told, as a real cell's executor does (MoveIt's trajectory
execution monitoring, ISO 10218's protective stop): a commanded motion is accepted only if, by
the driver's own forward kinematics of the scene's watched points (its monitored points and the
link capsules it names, each less its radius: a capsule's two ends in a scene of planes and
bands, its whole segment where a post or a mesh is; volumes.watched_points), no point comes
closer than Distmin to a wall, at the trajectory's points and between them; while executing, a
point closer than ``guard_margin`` stops the arm. No ROS.

The motion is checked as the driver will run it: its polynomial segments (``driver.Plan``),
sampled so that the tool and every monitored point move at most ``step`` (1 mm) between two
samples (each segment split by its chord, then again wherever a sample-to-sample chord is still
longer); at every sample the joint positions and velocities are checked against their limits,
and the accelerations are checked exactly (the extremes of each segment's cubic acceleration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Optional, Sequence

import numpy as np
from numba import njit

from roboturb_description.bundles import made
from roboturb_description.distance_kernel import segment_distance
from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import link_frames_into, wall_distance
from roboturb_description.mesh_tree import Tree, empty_tree, wall_tree
from roboturb_description.model import Model, roboturb_model
from roboturb_description.scene import BAND, PLANE, Scene, wall_arrays
from roboturb_description.volumes import watched_points

from .structs import WATCH_FIELDS, Arm, Watch

# what scan_motion found (out[0])
CLEAR, POSITION_LIMIT, VELOCITY_LIMIT, TOO_CLOSE, ACCELERATION_LIMIT = 0, 1, 2, 3, 4
MAX_SPLIT = 4096                 # samples of one segment at most (a 4 m swing at 1 mm)


@dataclass(frozen=True)
class GuardGeometry:
    """The scene as the guard reads it: watched points on link frames and walls (m).

    links (P,): index of the link frame (joint k's child) each point is fixed to; offsets (P, 3)
    in that frame, offsets_b (P, 3) a segment's second end (a point's own offset), slides (P,)
    1 for a segment; radius (P,) the volume a point stands for (its clearance is its distance
    less it); per wall its kind (W,) (scene.PLANE, BAND, POST, MESH), normals (W, 3) towards
    the free side (a cylinder's axis), w_off (W,) = n . (a point of the wall) (a cylinder's
    radius), centres (W, 3) a point of it (of a cylinder's axis), root (W,) a mesh's node in
    ``tree`` (mesh_tree.Tree); the tool point (tool_offset, on the last link) is watched for
    the sampling only. reach (n,): how far a watched point can move per unit of each joint's
    motion, at most (m/m, m/rad: :func:`joint_reach`), the bound by which the loop's
    protective stop skips the checks it does not need.
    """

    point_names: tuple
    wall_names: tuple
    links: np.ndarray
    offsets: np.ndarray
    offsets_b: np.ndarray
    slides: np.ndarray
    radius: np.ndarray
    kind: np.ndarray
    normals: np.ndarray
    w_off: np.ndarray
    centres: np.ndarray
    root: np.ndarray
    tree: Tree
    tool_offset: np.ndarray
    distmin: float
    reach: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def empty(self) -> bool:
        return len(self.wall_names) == 0 or len(self.point_names) == 0

    def arrays(self) -> Watch:
        """The watched points and walls as the compiled kernels take them (one reference:
        :class:`structs.Watch`, made on the first call; the kernels only read it).
        """
        watch = self.__dict__.get('_watch')
        if watch is None:
            watch = new_watch(self.links, self.offsets, self.offsets_b, self.slides,
                              self.radius, self.kind, self.normals, self.w_off, self.centres,
                              self.root, self.tree)
            object.__setattr__(self, '_watch', watch)      # frozen: the one cached field
        return watch

    def pair(self, k: int) -> tuple[str, str]:
        """(point, wall) names of pair index k = point * W + wall."""
        W = len(self.wall_names)
        return self.point_names[k // W], self.wall_names[k % W]


def guard_geometry(scene: Optional[Scene], model: Optional[Model] = None,
                   tool_offset: Optional[np.ndarray] = None) -> GuardGeometry:
    """The guard's arrays from a scene (None: nothing to guard) for the arm ``model`` (default:
    roboturb_description's): the link each joint moves (URDF child links, in joint order), the
    scene's watched points on them, the torch tip ``tool_offset`` (m, in the last link; default
    the model's). Raises ValueError naming a watched point on a link the arm does not have.
    """
    if tool_offset is None:
        model = model or roboturb_model()
        tool_offset = model.T_tool[:3, 3]
    tool = np.ascontiguousarray(tool_offset, dtype=float).reshape(3)
    if scene is None:
        return GuardGeometry((), (), *empty_geometry(), tool, 0.0)
    model = model or roboturb_model()
    link_names = [j.child for j in model.joints]
    index = {name: k for k, name in enumerate(link_names)}
    links = []
    watched = watched_points(scene, model)
    for m in watched:
        if m.link not in index:
            raise ValueError(f'{scene.source}: monitored point {m.name!r} is on link '
                             f'{m.link!r}, which the arm does not have (links: '
                             f'{", ".join(link_names)})')
        links.append(index[m.link])
    root, tree = wall_tree(scene.walls)
    links = np.array(links, dtype=np.int64)
    offsets = np.array([m.xyz for m in watched], dtype=float).reshape(-1, 3)
    offsets_b = np.array([m.end_b for m in watched], dtype=float).reshape(-1, 3)
    return GuardGeometry(
        tuple(m.name for m in watched), tuple(w.name for w in scene.walls), links, offsets,
        offsets_b, np.array([m.xyz_b is not None for m in watched], dtype=np.int64),
        np.array([m.radius for m in watched], dtype=float), *wall_arrays(scene.walls), root,
        tree, tool, float(scene.distmin), joint_reach(model, links, offsets, offsets_b))


def joint_reach(model: Model, links: np.ndarray, offsets: np.ndarray,
                offsets_b: np.ndarray) -> np.ndarray:
    """(n,) for each joint j, an upper bound of how far any watched point (either end of a
    segment; links, offsets, offsets_b as :class:`GuardGeometry`'s) moves per unit of q_j, in
    any posture: 1 for a prismatic joint; for a revolute one (a helical one adds its pitch) the
    point's farthest distance from the joint's axis, bounded by the chain's lengths from the
    joint to the point (each joint origin's offset, a prismatic joint's whole travel) plus the
    point's offset in its link.

    A motion from q_a to q_b moves every watched point by at most sum_j |q_b,j - q_a,j|
    reach_j (the straight joint path's length in the task space bounds the chord), and a
    point's distance to a wall changes by at most what the point moves (a segment's, by at
    most what its farther-moving end moves). A mesh's distance is signed by its nearest face:
    a point that goes round a sheet's edge (never through it) may read as behind the sheet
    without having come near it; the stop then comes once the points may have moved by the
    clearance that was left.
    """
    n = len(model.joints)
    hop = np.zeros(n)               # |p_i - p_(i-1)|: joint i's origin from the one before it
    for i, joint in enumerate(model.joints):
        hop[i] = np.linalg.norm(joint.origin[:3, 3])
        if joint.kind == 'P':
            lim = model.limits.get(joint.name)
            hop[i] += max(abs(lim.lower), abs(lim.upper)) if lim else np.inf
    ends = np.maximum(np.linalg.norm(offsets, axis=1), np.linalg.norm(offsets_b, axis=1))
    reach = np.zeros(n)
    for j, joint in enumerate(model.joints):
        beyond = links >= j
        if joint.kind == 'P':
            reach[j] = 1.0 if beyond.any() else 0.0
            continue
        chain = np.array([hop[j + 1:k + 1].sum() for k in links[beyond]])
        reach[j] = (chain + ends[beyond]).max() + abs(joint.pitch) if beyond.any() else 0.0
    return reach


def empty_geometry() -> tuple:
    """The arrays of a guard with nothing to watch (:func:`new_watch`'s order)."""
    return (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64),
            np.zeros(0), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)),
            np.zeros(0, np.int64), empty_tree())


@kernel
def _watch(arrays):
    links, offsets, offsets_b, slides, radius, kind, normals, w_off, centres, root, tree = arrays
    return Watch(links, offsets, offsets_b, slides, radius, kind, normals, w_off, centres, root,
                 tree)


@lru_cache(maxsize=1)
def empty_watch() -> Watch:
    """The :class:`structs.Watch` of a guard with nothing to watch (one, read only)."""
    return new_watch(*empty_geometry())


def new_watch(*arrays) -> Watch:
    """A :class:`structs.Watch` of GuardGeometry's arrays (links ... root, tree), which
    Python reads as its attributes.
    """
    I8, F8 = np.int64, np.float64
    return made(lambda *a: _watch(a), WATCH_FIELDS, arrays,
                (I8, F8, F8, I8, F8, I8, F8, F8, F8, I8, None))


@njit(cache=True, nogil=True, inline='always')
def _point(R, p, link, off, out):
    for i in range(3):
        out[i] = p[link, i] + R[link, i, 0] * off[0] + R[link, i, 1] * off[1] \
            + R[link, i, 2] * off[2]


@kernel(nogil=True)
def min_clearance(R, p, geo):
    """(smallest signed distance, its pair index point * W + wall) of the watched points to
    the walls, link frames (R (n, 3, 3), p (n, 3)) given; (inf, -1) with nothing to watch.
    A point's distance to a plane or a band is kernels.wall_distance's; a segment's, or any
    distance to a post or a mesh, distance_kernel.segment_distance's.
    """
    links, offsets, offsets_b, slides, radius = (geo.links, geo.offsets, geo.offsets_b,
                                                 geo.slides, geo.radius)
    kind, normals, w_off, centres, root, tree = (geo.kind, geo.normals, geo.w_off, geo.centres,
                                                 geo.root, geo.tree)
    W = normals.shape[0]
    best, where = np.inf, -1
    a, b, x, n = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for k in range(links.shape[0]):
        _point(R, p, links[k], offsets[k], a)
        if slides[k] == 1:
            _point(R, p, links[k], offsets_b[k], b)
        else:
            b[0], b[1], b[2] = a[0], a[1], a[2]
        for w in range(W):
            if slides[k] == 0 and (kind[w] == PLANE or kind[w] == BAND):
                d = wall_distance(kind[w], normals[w], w_off[w], centres[w], a, n)
            else:
                d = segment_distance((kind[w], normals[w], w_off[w], centres[w], root[w]), tree,
                                     a, b, x, n)[0]
            d -= radius[k]
            if d < best:
                best, where = d, k * W + w
    return best, where


@inner(nogil=True)
def _evaluate(c, tau, q, v):
    """Position and velocity (n,) of one polynomial segment c (6, n) at local time tau."""
    for j in range(c.shape[1]):
        a = c[5, j]
        b = 5.0 * c[5, j]
        for i in range(4, -1, -1):
            a = a * tau + c[i, j]
            if i > 0:
                b = b * tau + i * c[i, j]
        q[j] = a
        v[j] = b


@kernel(nogil=True)
def acceleration_peak(c, T, j):
    """(largest |acceleration|, its local time) of joint j along one quintic segment c (6, n)
    of duration T, exactly: at an end or where the jerk 6 c3 + 24 c4 t + 60 c5 t^2 vanishes
    (as :func:`roboturb_msgs_py.interpolation.acceleration_peaks`).
    """
    A, B, C = 60.0 * c[5, j], 24.0 * c[4, j], 6.0 * c[3, j]
    best, at = abs(2.0 * c[2, j]), 0.0
    roots = np.empty(3)
    roots[0] = T
    m = 1
    if A != 0.0:
        disc = B * B - 4.0 * A * C
        if disc >= 0.0:
            r = math.sqrt(disc)
            roots[1], roots[2] = (-B - r) / (2.0 * A), (-B + r) / (2.0 * A)
            m = 3
    elif B != 0.0:
        roots[1] = -C / B
        m = 2
    for k in range(m):
        tau = roots[k]
        if 0.0 < tau <= T:
            a = abs(2.0 * c[2, j] + tau * (6.0 * c[3, j] + tau * (12.0 * c[4, j]
                                                                  + tau * 20.0 * c[5, j])))
            if a > best:
                best, at = a, tau
    return best, at


@inner(nogil=True)
def _watched(arm, q, geo, tool, R, p, X):
    """The tool point (row 0), the watched points (rows 1..P) and their segments' second ends
    (rows P + 1..2P) at q into X (2P + 1, 3): a rigid segment's points move no farther than
    its ends do.
    """
    link_frames_into(arm.oR, arm.op, arm.ax, arm.prism, q, R, p)
    n = q.shape[0]
    _point(R, p, n - 1, tool, X[0])
    links, offsets, offsets_b, slides = geo.links, geo.offsets, geo.offsets_b, geo.slides
    P = links.shape[0]
    for k in range(P):
        _point(R, p, links[k], offsets[k], X[k + 1])
        if slides[k] == 1:
            _point(R, p, links[k], offsets_b[k], X[P + k + 1])
        else:
            for i in range(3):
                X[P + k + 1, i] = X[k + 1, i]


@njit(cache=True, inline='always')
def _copy_points(A, out):
    """Out = A (P, 3), element by element (an array's slice assignment compiles numpy's
    shape-error message).
    """
    for k in range(A.shape[0]):
        for r in range(3):
            out[k, r] = A[k, r]


@inner(nogil=True)
def _largest_move(A, B):
    m = 0.0
    for k in range(A.shape[0]):
        d = math.sqrt((A[k, 0] - B[k, 0]) ** 2 + (A[k, 1] - B[k, 1]) ** 2
                      + (A[k, 2] - B[k, 2]) ** 2)
        if d > m:
            m = d
    return m


@inner(nogil=True)
def _check_sample(t, q, v, limits, R, p, geo, scan, out):
    """Limits and clearance of one sample; True (and out filled) at the first violation.
    Until a sample is clear of scan[1] (out[6] = 1 from then on), the motion is held to
    scan[2] instead: an arm that starts nearer may move away or along, not nearer.
    """
    lower, upper, vmax = limits[0], limits[1], limits[2]
    for j in range(q.shape[0]):
        if q[j] < lower[j] or q[j] > upper[j]:
            out[0], out[1], out[2], out[3] = POSITION_LIMIT, t, j, q[j]
            return True
        if abs(v[j]) > vmax[j] * (1.0 + 1e-9):
            out[0], out[1], out[2], out[3] = VELOCITY_LIMIT, t, j, v[j]
            return True
    d, k = min_clearance(R, p, geo)
    if d < out[4]:
        out[4], out[5] = d, k
    if d >= scan[1]:
        out[6] = 1.0
    if d < (scan[1] if out[6] > 0.0 else min(scan[1], scan[2])):
        out[0], out[1], out[2], out[3] = TOO_CLOSE, t, k, d
        return True
    return False


@kernel(nogil=True)
def scan_motion(times, coeffs, arm, geo, limits, scan, out):
    """Check a motion of S polynomial segments (times (S + 1,), coeffs (S, 6, n), ascending
    powers of t - times[k]) sample by sample; returns the number of samples checked.

    arm: the arm (:class:`structs.Arm`; its kinematics); geo: the watched points and walls
    (:meth:`GuardGeometry.arrays`); limits = (lower, upper, vmax, amax); scan = [step (m),
    clearance threshold (m), the threshold until the motion first clears it (m), tool point in
    the last link (3)]. out (7,) = [what (CLEAR, POSITION_LIMIT, VELOCITY_LIMIT,
    TOO_CLOSE, ACCELERATION_LIMIT), time, joint or pair index, value, smallest clearance
    seen, its pair, cleared] (the first violation in time order; a segment's acceleration is
    checked, exactly, before its samples).
    """
    n = coeffs.shape[2]
    S = coeffs.shape[0]
    P = 2 * geo.links.shape[0] + 1
    step = scan[0]
    tool = scan[3:6]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    X0 = np.empty((P, 3))
    X1 = np.empty((P, 3))
    Xs = np.empty((P, 3))
    q = np.empty(n)
    v = np.empty(n)
    out[0], out[4], out[5], out[6] = CLEAR, np.inf, -1, 0.0
    samples = 0
    _evaluate(coeffs[0], 0.0, q, v)
    _watched(arm, q, geo, tool, R, p, X0)
    samples += 1
    if _check_sample(times[0], q, v, limits, R, p, geo, scan, out):
        return samples
    amax = limits[3]
    for s in range(S):
        T = times[s + 1] - times[s]
        c = coeffs[s]
        for j in range(n):
            a, tau = acceleration_peak(c, T, j)
            if a > amax[j] * (1.0 + 1e-9):
                out[0], out[1], out[2], out[3] = ACCELERATION_LIMIT, times[s] + tau, j, a
                return samples
        _evaluate(c, T, q, v)
        _watched(arm, q, geo, tool, R, p, X1)
        # a piece per step of the chord (a quarter more: the speed varies along a segment);
        # the whole segment again in more pieces where one moved a watched point over `step`
        parts = max(1, int(math.ceil(1.25 * _largest_move(X0, X1) / step)))
        cleared = out[6]
        while True:
            _copy_points(X0, Xs)
            out[6] = cleared              # a finer pass starts where the segment starts
            worst = 0.0
            for i in range(1, parts + 1):
                _evaluate(c, T * i / parts, q, v)
                _watched(arm, q, geo, tool, R, p, X1)
                worst = max(worst, _largest_move(Xs, X1))
                _copy_points(X1, Xs)
                samples += 1
                if _check_sample(times[s] + T * i / parts, q, v, limits, R, p, geo, scan,
                                 out):
                    return samples
            if worst <= step or parts >= MAX_SPLIT:
                break
            parts = min(MAX_SPLIT, int(math.ceil(parts * worst / step)) + 1)
        _copy_points(X1, X0)
    return samples


@dataclass
class Violation:
    """What a check found: the reason in words and the numbers behind it."""

    reason: str
    time: float
    value: float


def check_motion(times: np.ndarray, coeffs: np.ndarray, arm: Arm, geometry: GuardGeometry,
                 limits: tuple, threshold: Optional[float], step: float = 1e-3,
                 joint_names: Sequence[str] = (), origin: Optional[float] = None,
                 start_threshold: float = math.inf) -> tuple[Optional[Violation], float]:
    """Check a motion (segments as :func:`scan_motion` takes them) against the joint limits
    (limits = (lower, upper, vmax, amax)) and, with a ``threshold``, the walls (until the
    motion is first clear of it, ``start_threshold`` where that is lower: the clearance of an
    arm that starts nearer); times are reported from ``origin`` (default times[0]). Returns
    (the first violation or None, the smallest clearance).
    """
    lower, upper, vmax, amax = (np.ascontiguousarray(x, dtype=float) for x in limits)
    names = list(joint_names) or [f'joint {j + 1}' for j in range(coeffs.shape[2])]
    times = np.ascontiguousarray(times, dtype=float)
    coeffs = np.ascontiguousarray(coeffs, dtype=float)
    t0 = float(times[0] if origin is None else origin)
    geo = geometry.arrays() if (threshold is not None and not geometry.empty) else empty_watch()
    scan = np.concatenate([[step, -math.inf if threshold is None else threshold,
                            start_threshold], geometry.tool_offset])
    out = np.zeros(7)
    scan_motion(times, coeffs, arm, geo, (lower, upper, vmax, amax), scan, out)
    what, t, index, value, smallest = int(out[0]), float(out[1]) - t0, int(out[2]), \
        float(out[3]), float(out[4])
    if what == CLEAR:
        return None, smallest
    if what == POSITION_LIMIT:
        return Violation(f'{names[index]} at {value:.4f} leaves its position limits '
                         f'[{lower[index]:g}, {upper[index]:g}] at t = {t:.3f} s', t,
                         value), smallest
    if what == ACCELERATION_LIMIT:
        return Violation(f'{names[index]} acceleration {value:.4g} above its limit '
                         f'{amax[index]:g} at t = {t:.3f} s', t, value), smallest
    if what == VELOCITY_LIMIT:
        return Violation(f'{names[index]} velocity {value:.4g} above its limit '
                         f'{vmax[index]:g} at t = {t:.3f} s', t, value), smallest
    point, wall = geometry.pair(index)
    below = threshold if out[6] > 0 else min(threshold, start_threshold)
    return Violation(f'{point} at {value * 1e3:.1f} mm from {wall} at t = {t:.3f} s (below '
                     f'{below * 1e3:.1f} mm)', t, value), smallest
