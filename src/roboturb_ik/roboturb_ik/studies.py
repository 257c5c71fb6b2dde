"""Numerical studies of the seed's examples (seed 001): the four-bar gain sweep of Fig. 6.4
and its stability bound (§6.3.1); the chapter-3 methods against the Davies solver on a closed
path repeated (§3.5-3.6); a synthetic serpentine layer for benchmarks and a collision plane
placed on it as the seed's §7.3 set-up.
"""

from __future__ import annotations

import math

import numpy as np

from roboturb_description.scene import Plane

from .closure import ClosureError, ClosureSettings, closure_norm, integrate_step
from .models import Model, model_q0
from .network import KinematicNetwork, Partition


def fourbar_primary_path(model: Model) -> np.ndarray:
    """q_A(t) = pi/4 + pi/4 sin(pi t / 8), t = 0..4 s every dt = 0.01 s (§6.3.1)."""
    study = model.data['study']
    t = np.arange(0.0, study['duration'] + 1e-12, study['dt'])
    return math.pi / 4 + math.pi / 4 * np.sin(math.pi * t / 8)


def fourbar_sweep(model: Model, gains, iterations) -> list[dict]:
    """Largest closure error over the path for each gain K (1/s) and iteration count (Fig. 6.4).

    Diverging runs report inf.
    """
    dt = model.data['study']['dt']
    qa = fourbar_primary_path(model)
    rows = []
    for K in gains:
        for it in iterations:
            q = model_q0(model)
            net = KinematicNetwork(model.joints, model.root, q, lam=3)
            part = Partition(net, ['A'])
            ev = net.evaluate(q)
            settings = ClosureSettings(ke_dt=min(K * dt, 1.999), max_iter=it)
            settings.ke_dt = K * dt   # the sweep deliberately crosses the stability bound
            worst = 0.0
            try:
                with np.errstate(all='ignore'):
                    for k in range(1, qa.size):
                        q, ev, _ = integrate_step(net, part, q, np.array([qa[k] - qa[k - 1]]),
                                                  ev, settings, iterations=it)
                        worst = max(worst, closure_norm(ev))
                        if worst > 1e3:
                            raise ClosureError('diverged')
            except (ClosureError, np.linalg.LinAlgError):
                worst = math.inf
            rows.append({'K': K, 'iterations': it, 'max_closure': worst})
    return rows


def fourbar_stability_bound(model: Model, iterations: int = 1, lower: float = 100.0,
                            upper: float = 400.0, tol: float = 0.05) -> float:
    """The largest gain K (1/s) whose run stays bounded (max closure < 1e-3) over the path of
    Fig. 6.4, by bisection between a stable ``lower`` and an unstable ``upper``.
    """
    def stable(K: float) -> bool:
        e = fourbar_sweep(model, [K], [iterations])[0]['max_closure']
        return bool(np.isfinite(e) and e < 1e-3)

    if not stable(lower) or stable(upper):
        raise ValueError(f'the bound is not between K = {lower} and {upper}')
    while upper - lower > tol:
        mid = 0.5 * (lower + upper)
        if stable(mid):
            lower = mid
        else:
            upper = mid
    return lower


def serpentine_poses(T0: np.ndarray, beads: int = 10, length: float = 0.3, step: float = 0.002,
                     x0: float = 0.27, dx: float = 0.006, speed: float = 0.025,
                     tilt: float = 0.1
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A synthetic layer: ``beads`` passes along y (the rail) of ``length`` m, ``dx`` apart in x,
    alternating direction, a 20 mm wave in z and a +-``tilt`` rad torch tilt about y; orientation
    and height from T0. Returns poses (N, 4, 4), times at ``speed`` m/s and the bead number (1..).
    """
    poses, t, bead = [], [], []
    time = 0.0
    ys = np.arange(0.0, length, step)
    for b in range(beads):
        for y in (ys if b % 2 == 0 else ys[::-1]):
            T = T0.copy()
            T[0, 3], T[1, 3] = x0 + dx * b, 0.05 + y
            T[2, 3] += 0.02 * math.sin(6 * y)
            a = tilt * math.sin(4 * y)
            Ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0],
                           [-math.sin(a), 0, math.cos(a)]])
            T[:3, :3] = T0[:3, :3] @ Ry
            poses.append(T)
            time += step / speed
            t.append(time)
            bead.append(b + 1)
    return np.array(poses), np.array(t), np.array(bead)


def closed_lap_poses(T0: np.ndarray, points: int = 200, laps: int = 3) -> np.ndarray:
    """A closed torch path through T0 repeated ``laps`` times (laps * points, 4, 4): an
    ellipse of 100 x 160 mm in x, y with a 20 mm wave in z and the torch tilted by up to 0.15
    rad about x and 0.1 rad about y (the chapter-3 comparison, seed 001 §3.5-3.6).
    """
    s = np.linspace(0.0, 2 * np.pi, points, endpoint=False)
    lap = np.repeat(T0[None].astype(float), points, axis=0)
    lap[:, 0, 3] += 0.05 * np.cos(s) - 0.05
    lap[:, 1, 3] += 0.08 * np.sin(s)
    lap[:, 2, 3] += 0.02 * np.sin(2 * s)
    for k, a in enumerate(s):
        rx, ry = 0.15 * math.sin(a), 0.1 * math.cos(a)
        Rx = np.array([[1, 0, 0], [0, math.cos(rx), -math.sin(rx)],
                       [0, math.sin(rx), math.cos(rx)]])
        Ry = np.array([[math.cos(ry), 0, math.sin(ry)], [0, 1, 0],
                       [-math.sin(ry), 0, math.cos(ry)]])
        lap[k, :3, :3] = T0[:3, :3] @ Rx @ Ry
    return np.tile(lap, (laps, 1, 1))


def lap_drift(q: np.ndarray, points: int) -> dict[str, float]:
    """Joint-space drift of a solution over repeated laps (q (laps * points, n)): the largest
    change of any joint at the same path point from one lap to the next (per lap, the worst
    lap) and from the first lap to the last (repeatability).
    """
    laps = len(q) // points
    Q = q[:laps * points].reshape(laps, points, -1)
    per_lap = np.abs(np.diff(Q, axis=0)).max(axis=(1, 2)) if laps > 1 else np.zeros(1)
    return {'drift_per_lap': float(per_lap.max()), 'drift_last_lap': float(per_lap[-1]),
            'repeatability': float(np.abs(Q[-1] - Q[0]).max())}


def compare_on_closed_laps(ik, methods, points: int = 200, laps: int = 3,
                           q0: np.ndarray | None = None) -> list[dict]:
    """The Davies solver and each chapter-3 method (roboturb_ik.baselines) on the same closed
    path repeated ``laps`` times from the same start: drift per lap, repeatability, largest
    deviation from the Davies solution, microseconds per point, where a method failed.
    Returns one row per solver; ``q`` holds its joint solution. The methods solve the 6-D
    pose, so the Davies solver does too (``torch_axis_free`` off).
    """
    import dataclasses

    from .baselines import EQUATION, ClassicIK
    from .roboturb import RoboturbIK

    if ik.settings.torch_axis_free:
        ik = RoboturbIK(ik.model, dataclasses.replace(ik.settings, torch_axis_free=False))
    q0 = np.array(ik.model.data['initial'], float) if q0 is None else np.asarray(q0, float)
    poses = closed_lap_poses(ik.tool_pose(q0), points, laps)
    t = np.arange(len(poses)) * 0.05
    ik.solve(poses[:3], t[:3], q0)                     # load the compiled kernel
    r = ik.solve(poses, t, q0)
    rows = [{'method': 'davies', 'equation': '6.16, 7.1', 'failed_at': -1, 'q': r.q,
             'us_per_point': float(np.median(r.step_ns[1:]) / 1e3),
             'max_pose_error': float(max(r.closure_pos.max(), r.closure_rot.max())),
             'from_davies': 0.0, **lap_drift(r.q, points)}]
    for method in methods:
        b = ClassicIK(ik, method).solve(poses, r.q[0])
        row = {'method': method, 'equation': EQUATION[method], 'q': b.q,
               'failed_at': -1 if b.failed_at is None else int(b.failed_at),
               'reason': b.reason, 'us_per_point': b.wall_s / max(len(b.q), 1) * 1e6,
               'max_pose_error': b.max_pose_error}
        if b.failed_at is None:
            row.update(lap_drift(b.q, points))
            row['from_davies'] = float(np.abs(b.q - r.q).max())
        else:
            row.update({'drift_per_lap': math.nan, 'drift_last_lap': math.nan,
                        'repeatability': math.nan, 'from_davies': math.nan})
        rows.append(row)
    return rows


def plane_for_bead(elbow: np.ndarray, bead: np.ndarray, first_bead: int, normal: np.ndarray,
                   distmin: float) -> Plane:
    """A collision plane with the given normal placed so that a free-mode solution's elbow
    points (N, 3), on beads numbered ``bead`` (N,), keep more than Distmin from it on every bead
    before ``first_bead`` and come closer than Distmin on ``first_bead`` (the seed's §7.3 set-up,
    collision control from the 7th bead).
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    h = elbow @ n
    beads = np.unique(bead)
    before = beads[beads < first_bead]
    if before.size == 0 or first_bead not in beads:
        raise ValueError(f'need beads before and at bead {first_bead}, have {beads.tolist()}')
    h_before = min(h[bead == b].min() for b in before)
    h_at = h[bead == first_bead].min()
    if not h_at < h_before:
        raise ValueError(f'the elbow does not come closer along {n.tolist()} on bead '
                         f'{first_bead} than before it')
    threshold = 0.5 * (h_before + h_at)
    return Plane('plane', (threshold - distmin) * n, n)
