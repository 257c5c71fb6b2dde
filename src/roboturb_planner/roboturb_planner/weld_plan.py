"""The weld plan's samples: per layer every bead welded in one direction at the weld speed, the
return along the same bead with the pilot arc only (§2.4.2), a transit to the next bead; the
contour of the eroded region as layer 0 at the contour speed (§7.2.1).

Fields and meanings are those of /roboturb/plan (ARCHITECTURE.md), declared once in the
contract's ROS-free layout module.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from roboturb_msgs_py.layout import KIND_CONTOUR, KIND_RETURN, KIND_TRANSIT, KIND_WELD, PLAN_DTYPE

from .bezier import BezierNetwork
from .layers import Layer
from .paths import chord_samples, oriented_normals, path_tangent


@dataclass
class TimingSettings:
    weld_speed: float = 0.025       # m/s (§7.2.2)
    return_speed: float = 0.05      # m/s, pilot arc only
    transit_speed: float = 0.05     # m/s
    contour_speed: float = 0.020    # m/s (§7.2.1)
    lead_in: float = 2.0            # s before the first sample of a layer
    dwell: float = 0.5              # s at every change of segment (arc on/off, turn-around)
    transit_step: float = 0.005     # m between transit samples
    delta: float = 1e-4             # chord tolerance, m (eq. 2.1)
    max_step: float = 0.01          # longest step on a straight stretch, m
    max_axis_rate: float = 0.5      # rad/s, fastest turn of the torch axis off the bead


SAME_POINT = 1e-9               # m: consecutive samples nearer than this are one


@dataclass
class _Segment:
    uv: np.ndarray
    kind: int
    bead: int
    speed: float
    t_dir: np.ndarray | None = None     # welding direction per sample (kept on returns)
    frames: tuple | None = None         # (points, torch axes, directions) before the offset
    fixed_t: np.ndarray | None = None   # keep this direction (projected on the tangent plane)


ORIENTATION_WINDOW = 0.015   # m: the torch follows the surface normal at the bead's scale


def _frames(S: BezierNetwork, uv: np.ndarray, outward: np.ndarray):
    d = S.evaluate(uv[:, 0], uv[:, 1])
    n_out = oriented_normals(d, outward)
    if len(uv) > 3:
        # pits of a few millimetres would swing the torch from sample to sample: average the
        # normal along the path over ORIENTATION_WINDOW (one sigma)
        step = np.linalg.norm(np.diff(d.S, axis=0), axis=1).mean()
        if step > 0:
            n_out = gaussian_filter1d(n_out, ORIENTATION_WINDOW / step, axis=0, mode='nearest')
            n_out /= np.linalg.norm(n_out, axis=1)[:, None]
    tan = path_tangent(uv)
    t = d.Su * tan[:, :1] + d.Sv * tan[:, 1:]
    norm = np.linalg.norm(t, axis=1)
    ok = norm > 0
    t[ok] /= norm[ok, None]
    if len(uv) > 3:
        step = np.linalg.norm(np.diff(d.S, axis=0), axis=1).mean()
        if step > 0:    # the welding direction at the bead's scale too
            t = gaussian_filter1d(t, ORIENTATION_WINDOW / step, axis=0, mode='nearest')
    t -= np.sum(t * n_out, axis=1)[:, None] * n_out
    norm = np.linalg.norm(t, axis=1)
    ok = norm > 1e-15
    t[ok] /= norm[ok, None]
    if not ok.all():
        good = np.flatnonzero(ok)
        t[~ok] = t[good[np.argmin(np.abs(good[:, None] - np.flatnonzero(~ok)[None]), axis=0)]] \
            if good.size else np.array([1.0, 0.0, 0.0])
    return d.S, -n_out, t


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle (rad) between unit vectors a and b (rows)."""
    return np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))


def _segment_frames(S: BezierNetwork, segs: list[_Segment], k: int, outward: np.ndarray):
    """Points, torch axes and directions of segment k (computed once and kept on it)."""
    seg = segs[k]
    if seg.frames is not None:
        return seg.frames
    if seg.kind == KIND_RETURN and k > 0 and segs[k - 1].frames is not None:
        # the return retraces its weld exactly, with the weld's directions
        P, n_in, t_dir = (a[::-1].copy() for a in segs[k - 1].frames)
    else:
        P, n_in, t_dir = _frames(S, seg.uv, outward)
    if seg.fixed_t is not None:
        t_dir = seg.fixed_t - (n_in @ seg.fixed_t)[:, None] * n_in
        t_dir /= np.linalg.norm(t_dir, axis=1)[:, None]
    seg.frames = (P, n_in, t_dir)
    return seg.frames


def _assemble(S: BezierNetwork, segs: list[_Segment], layer: int, offset_vec: np.ndarray,
              outward: np.ndarray, timing: TimingSettings) -> np.ndarray:
    """Samples of consecutive segments with times (lead-in, dwell at each segment change).

    Returns keep the directions of their weld; transits blend the torch axis and direction of
    the previous segment's end into the next segment's start, so the torch never jumps or spins,
    and take at least the time to turn at ``max_axis_rate``.
    """
    parts = []
    time = timing.lead_in
    prev_end = prev_n = None
    for k, seg in enumerate(segs):
        P, n_in, t_dir = _segment_frames(S, segs, k, outward)
        if seg.kind == KIND_TRANSIT and k > 0:
            # blend the torch axis and direction from the previous segment's end into the next
            # segment's start: no jump of the torch at either end of the transit
            n0, t0 = segs[k - 1].frames[1][-1], segs[k - 1].t_dir[-1]
            if k + 1 < len(segs):
                _, n_next, t_next = _segment_frames(S, segs, k + 1, outward)
                n1, t1 = n_next[0], t_next[0]
            else:
                n1, t1 = n0, t0
            w = np.linspace(0.0, 1.0, len(P) + 2)[1:-1, None]
            n_in = (1 - w) * n0 + w * n1
            n_in /= np.linalg.norm(n_in, axis=1)[:, None]
            if seg.fixed_t is None:
                t_dir = (1 - w) * t0 + w * t1
            t_dir = t_dir - np.sum(t_dir * n_in, axis=1)[:, None] * n_in
            t_dir /= np.linalg.norm(t_dir, axis=1)[:, None]
            seg.frames = (P, n_in, t_dir)
        seg.t_dir = t_dir
        # a sample on top of the previous one (a boundary loop of one point, closed on itself:
        # a fine, noisy scan's speck of erosion) would give two samples the same time
        keep = np.r_[True, np.linalg.norm(np.diff(P, axis=0), axis=1) > SAME_POINT]
        P, n_in, t_dir = P[keep], n_in[keep], t_dir[keep]
        P = P + offset_vec
        a = np.zeros(len(P), dtype=PLAN_DTYPE)
        a['x'], a['y'], a['z'] = P.T
        a['nx'], a['ny'], a['nz'] = n_in.T
        a['tx'], a['ty'], a['tz'] = t_dir.T
        a['layer'], a['bead'], a['kind'] = layer, seg.bead, seg.kind
        if prev_end is not None:
            gap = np.linalg.norm(P[0] - prev_end)
            turn = _angle(prev_n, n_in[0])
            time += timing.dwell if gap < 1e-9 else max(gap / seg.speed,
                                                         turn / timing.max_axis_rate)
        steps = np.linalg.norm(np.diff(P, axis=0), axis=1) / seg.speed
        if seg.kind == KIND_TRANSIT:
            # off the bead the torch may slow down so that it turns at most max_axis_rate
            steps = np.maximum(steps, _angle(n_in[:-1], n_in[1:]) / timing.max_axis_rate)
        a['t'] = time + np.concatenate([[0.0], np.cumsum(steps)])
        time = float(a['t'][-1])
        prev_end, prev_n = P[-1], n_in[-1]
        parts.append(a)
    return np.concatenate(parts) if parts else np.zeros(0, dtype=PLAN_DTYPE)


def layer_samples(S: BezierNetwork, layer: Layer, z: np.ndarray, outward: np.ndarray,
                  timing: TimingSettings) -> np.ndarray:
    """Samples of one deposition layer: weld, return, transit for every bead (beads 1..)."""
    segs: list[_Segment] = []
    welds = [chord_samples(S, b.uv, timing.delta, timing.max_step, outward)
             for b in layer.beads]
    for i, uv in enumerate(welds):
        segs.append(_Segment(uv, KIND_WELD, i + 1, timing.weld_speed))
        segs.append(_Segment(uv[::-1], KIND_RETURN, i + 1, timing.return_speed))
        if i + 1 < len(welds):
            segs.append(_Segment(_transit(S, uv[0], welds[i + 1][0], timing.transit_step),
                                 KIND_TRANSIT, i + 2, timing.transit_speed))
    return _assemble(S, segs, layer.k, layer.offset * z, outward, timing)


def _transit(S: BezierNetwork, a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    """Intermediate (u, v) points from a to b (both excluded), about ``step`` m apart."""
    pa, pb = S.points(np.array([a[0], b[0]]), np.array([a[1], b[1]]))
    n = max(2, int(np.ceil(np.linalg.norm(pb - pa) / step)))
    w = np.linspace(0.0, 1.0, n + 1)[1:-1, None]
    if len(w) == 0:
        w = np.array([[0.5]])
    return (1 - w) * a + w * b


def contour_samples(S: BezierNetwork, loops, outward: np.ndarray, timing: TimingSettings,
                    t_ref: np.ndarray) -> np.ndarray:
    """Layer 0: each boundary loop traversed once at the contour speed, transits between.

    Along a closed contour the tangent turns a full circle; the torch (round) is not turned
    with it: the direction kept is ``t_ref`` (the region's long direction) on the tangent plane.
    """
    segs = []
    for i, lp in enumerate(loops):
        uv = np.vstack([lp.uv, lp.uv[:1]])
        uv = chord_samples(S, uv, timing.delta, timing.max_step, outward)
        if i > 0:
            segs.append(_Segment(_transit(S, segs[-1].uv[-1], uv[0], timing.transit_step),
                                 KIND_TRANSIT, 0, timing.transit_speed, fixed_t=t_ref))
        segs.append(_Segment(uv, KIND_CONTOUR, 0, timing.contour_speed, fixed_t=t_ref))
    return _assemble(S, segs, 0, np.zeros(3), outward, timing)
