"""Numerical studies of the seed's examples: the four-bar gain sweep of Fig. 6.4 (§6.3.1)."""

from __future__ import annotations

import math

import numpy as np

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
