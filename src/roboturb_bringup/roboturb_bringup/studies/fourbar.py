"""Seed 001, Fig. 6.4: the four-bar's largest closure error against the error-control gain K
and the iterations per step (§6.3.1, eq. 6.16-6.18), on the seed's four-bar (a1 = a3 = 0.5,
a2 = a4 = 1.0 m: a parallelogram, where plain Euler is already exact) and on a general one
(coupler 0.8 m), and the gain beyond which the correction diverges.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_description.model import Model, load_model, model_q0
from roboturb_ik.closure import ClosureError, ClosureSettings, closure_norm, integrate_step
from roboturb_ik.network import KinematicNetwork, Partition

from .output import save_png, write_table

GAINS = (1, 5, 10, 25, 50, 75, 90, 100, 110, 125, 150, 175, 190, 199, 210, 250)
ITERATIONS = (1, 2, 3, 4)
MODELS = (('fourbar', "the seed's four-bar (a parallelogram: Euler exact)"),
          ('fourbar_general', 'general four-bar (coupler 0.8 m)'))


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


def run(out: Path) -> dict:
    """Write Fig. 6.4 for both four-bars (PNG, CSV); return best gains and bounds."""
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {}
    rows = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, (name, label) in zip(axes, MODELS):
        model = load_model(name)
        dt = model.data['study']['dt']
        table = fourbar_sweep(model, GAINS, ITERATIONS)
        e = {(r['K'], r['iterations']): r['max_closure'] for r in table}
        rows += [(name, r['K'], r['iterations'], r['max_closure']) for r in table]
        floor = 1e-17
        for it in ITERATIONS:
            y = np.array([e[(K, it)] for K in GAINS])
            ax.semilogy(GAINS, np.where(np.isfinite(y), np.maximum(y, floor), np.nan),
                        'o-', ms=3, label=f'{it} iteration{"s" if it > 1 else ""}')
        bound = fourbar_stability_bound(model, 2)
        ax.axvline(1 / dt, color='k', ls=':', lw=0.8)
        ax.axvline(bound, color='r', ls='--', lw=0.8)
        ax.set(xlabel='K (1/s)', title=label)
        ax.grid(alpha=0.3)
        stable = [K for K in GAINS if np.isfinite(e[(K, 2)]) and e[(K, 2)] < 1e-3]
        summary[f'{name}_best_K_2_iterations'] = float(min(stable, key=lambda K: e[(K, 2)]))
        summary[f'{name}_max_closure_at_1_over_dt'] = float(e[(int(round(1 / dt)), 2)])
        summary[f'{name}_stable_up_to_K'] = bound
    axes[0].set_ylabel('largest closure error over the path (m)')
    axes[1].legend(fontsize=8)
    fig.suptitle('Fig. 6.4: closure error against the gain K (dotted: K = 1/dt; dashed: '
                 'measured bound, 2 iterations).\nThe error update is e <- (1 - K dt) e, so it '
                 'diverges beyond K dt = 2 (K = 200 for dt = 0.01 s); the seed\'s "about 190" '
                 'is the last stable gain of its sweep.', fontsize=9)
    fig.tight_layout()
    save_png(fig, out / 'fig_6_04_fourbar_gain.png')
    write_table(out / 'fig_6_04_fourbar_gain.csv', ('model', 'K', 'iterations', 'max_closure'),
                rows)
    return summary
