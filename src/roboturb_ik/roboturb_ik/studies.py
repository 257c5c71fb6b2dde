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
