"""Recursive de Casteljau subdivision of Bézier patch pairs, compiled (numba).

The same method as seed 001, §2.2 describes and intersection.py applies level by level: a pair
of bicubic patches whose control-point boxes overlap is split (each patch whose box diagonal is
still >= eps into four) until both diagonals are below eps; the box centres are the points. Here
each initial pair is refined depth-first with an explicit stack, without temporaries.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _box(net, lo, hi):
    for k in range(3):
        lo[k] = net[0, 0, k]
        hi[k] = net[0, 0, k]
    for a in range(4):
        for b in range(4):
            for k in range(3):
                v = net[a, b, k]
                if v < lo[k]:
                    lo[k] = v
                if v > hi[k]:
                    hi[k] = v


@njit(cache=True, nogil=True)
def _overlap(lo_a, hi_a, lo_b, hi_b):
    for k in range(3):
        flat = (hi_a[k] - lo_a[k]) == 0.0 or (hi_b[k] - lo_b[k]) == 0.0
        if flat:
            if lo_a[k] > hi_b[k] or lo_b[k] > hi_a[k]:
                return False
        elif lo_a[k] >= hi_b[k] or lo_b[k] >= hi_a[k]:
            return False
    return True


@njit(cache=True, nogil=True, inline='always')
def _halves(p0, p1, p2, p3):
    """De Casteljau's subdivision at t = 1/2 of the cubic with control points p0..p3: the
    control points of its first half and of its second half (two 4-tuples).
    """
    a1 = 0.5 * (p0 + p1)
    bb = 0.5 * (p1 + p2)
    c2 = 0.5 * (p2 + p3)
    d = 0.5 * (a1 + bb)
    e = 0.5 * (bb + c2)
    f = 0.5 * (d + e)
    return (p0, a1, d, f), (f, e, c2, p3)


@njit(cache=True, nogil=True)
def _split_u(net, lo_out, hi_out):
    for b in range(4):
        for k in range(3):
            lo, hi = _halves(net[0, b, k], net[1, b, k], net[2, b, k], net[3, b, k])
            for a in range(4):
                lo_out[a, b, k] = lo[a]
                hi_out[a, b, k] = hi[a]


@njit(cache=True, nogil=True)
def _split_v(net, lo_out, hi_out):
    for a in range(4):
        for k in range(3):
            lo, hi = _halves(net[a, 0, k], net[a, 1, k], net[a, 2, k], net[a, 3, k])
            for b in range(4):
                lo_out[a, b, k] = lo[b]
                hi_out[a, b, k] = hi[b]


@njit(cache=True, nogil=True)
def _copy_net(src, dst):
    """Copy the net src (4, 4, 3) into dst element by element: an array assigned to an array
    slice compiles numba's shape-error message and with it the unicode code (seconds of every
    warm-up).
    """
    for a in range(4):
        for b in range(4):
            for k in range(3):
                dst[a, b, k] = src[a, b, k]


@njit(cache=True, nogil=True)
def _copy3(src, dst):
    """Copy src (3,) into dst element by element (as :func:`_copy_net`)."""
    for k in range(3):
        dst[k] = src[k]


@njit(cache=True, nogil=True)
def _quarters(net, out, ul, uh):
    """out[0..3] = (u lo, v lo), (u hi, v lo), (u lo, v hi), (u hi, v hi); ul, uh: buffers."""
    _split_u(net, ul, uh)
    _split_v(ul, out[0], out[2])
    _split_v(uh, out[1], out[3])


@njit(cache=True, nogil=True)
def _push_quarters(top, split, kept, scratch):
    """Replace stack entry ``top`` by the children of its patch in ``split`` that still overlap
    the patch in ``kept`` (copied as it is). split, kept = (nets, boxes, (u, v, size)) stacks;
    scratch = (q, ul, uh, other, olo, ohi, ouv, lo, hi). Returns (new top, children examined).
    """
    s_split, box_split, uv_split = split
    s_other, box_other, uv_other = kept
    q, ul, uh, other, olo, ohi, ouv, lo, hi = scratch
    _quarters(s_split[top], q, ul, uh)
    u0, v0, z0 = uv_split[top, 0], uv_split[top, 1], uv_split[top, 2]
    _copy_net(s_other[top], other)
    _copy3(box_other[top, 0], olo)
    _copy3(box_other[top, 1], ohi)
    _copy3(uv_other[top], ouv)
    offs = ((0.0, 0.0), (0.5, 0.0), (0.0, 0.5), (0.5, 0.5))
    for i in range(4):
        _box(q[i], lo, hi)
        if not _overlap(lo, hi, olo, ohi):
            continue
        _copy_net(q[i], s_split[top])
        _copy3(lo, box_split[top, 0])
        _copy3(hi, box_split[top, 1])
        uv_split[top, 0] = u0 + offs[i][0] * z0
        uv_split[top, 1] = v0 + offs[i][1] * z0
        uv_split[top, 2] = 0.5 * z0
        _copy_net(other, s_other[top])
        _copy3(olo, box_other[top, 0])
        _copy3(ohi, box_other[top, 1])
        _copy3(ouv, uv_other[top])
        top += 1
    return top, 4


@njit(cache=True, nogil=True)
def _diag(lo, hi):
    return math.sqrt((hi[0] - lo[0]) ** 2 + (hi[1] - lo[1]) ** 2 + (hi[2] - lo[2]) ** 2)


@njit(cache=True, nogil=True)
def subdivide_pairs(nets_a, uv_a, nets_b, uv_b, ia, ib, eps, max_out, max_depth):
    """Refine the initial pairs (ia[k], ib[k]) of unit patches; returns (xyz, uv_a, uv_b, n,
    examined) with n the number of points (-1 if more than max_out).

    Stack entries carry both nets, their boxes and (u, v, size); children are tested for
    overlap before they are pushed.
    """
    out_x = np.empty((max_out, 3))
    out_ua = np.empty((max_out, 2))
    out_ub = np.empty((max_out, 2))
    n = 0
    examined = 0
    cap = 4 * (2 * max_depth + 4)
    sa = np.empty((cap, 4, 4, 3))
    sb = np.empty((cap, 4, 4, 3))
    box_a = np.empty((cap, 2, 3))
    box_b = np.empty((cap, 2, 3))
    sua = np.empty((cap, 3))      # u, v, size
    sub = np.empty((cap, 3))
    q = np.empty((4, 4, 4, 3))
    ul = np.empty((4, 4, 3))
    uh = np.empty((4, 4, 3))
    other = np.empty((4, 4, 3))
    olo = np.empty(3)
    ohi = np.empty(3)
    ouv = np.empty(3)
    lo = np.empty(3)
    hi = np.empty(3)
    scratch = (q, ul, uh, other, olo, ohi, ouv, lo, hi)
    stack_a, stack_b = (sa, box_a, sua), (sb, box_b, sub)
    min_size = 0.5 ** max_depth
    for p in range(ia.shape[0]):
        _copy_net(nets_a[ia[p]], sa[0])
        _copy_net(nets_b[ib[p]], sb[0])
        _box(sa[0], box_a[0, 0], box_a[0, 1])
        _box(sb[0], box_b[0, 0], box_b[0, 1])
        examined += 1
        if not _overlap(box_a[0, 0], box_a[0, 1], box_b[0, 0], box_b[0, 1]):
            continue
        sua[0, 0], sua[0, 1], sua[0, 2] = uv_a[ia[p], 0], uv_a[ia[p], 1], 1.0
        sub[0, 0], sub[0, 1], sub[0, 2] = uv_b[ib[p], 0], uv_b[ib[p], 1], 1.0
        top = 1
        while top > 0:
            top -= 1
            da = _diag(box_a[top, 0], box_a[top, 1])
            db = _diag(box_b[top, 0], box_b[top, 1])
            if (da < eps and db < eps) or min(sua[top, 2], sub[top, 2]) < min_size:
                if n >= max_out:
                    return out_x, out_ua, out_ub, -1, examined
                for k in range(3):
                    out_x[n, k] = 0.25 * (box_a[top, 0, k] + box_a[top, 1, k]
                                          + box_b[top, 0, k] + box_b[top, 1, k])
                out_ua[n, 0] = sua[top, 0] + 0.5 * sua[top, 2]
                out_ua[n, 1] = sua[top, 1] + 0.5 * sua[top, 2]
                out_ub[n, 0] = sub[top, 0] + 0.5 * sub[top, 2]
                out_ub[n, 1] = sub[top, 1] + 0.5 * sub[top, 2]
                n += 1
                continue
            # split the larger box of the pair (the one still above eps)
            if da >= eps and (da >= db or db < eps):
                top, k = _push_quarters(top, stack_a, stack_b, scratch)
            else:
                top, k = _push_quarters(top, stack_b, stack_a, scratch)
            examined += k
    return out_x, out_ua, out_ub, n, examined
