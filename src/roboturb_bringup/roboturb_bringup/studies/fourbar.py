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
from roboturb_ik.closure import ClosureError, closure_norm, euler_step
from roboturb_ik.network import Evaluation, KinematicNetwork, Partition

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

    Every (K, iterations) run is integrated at once, as one stack of configurations: each step
    is eq. 6.16 then ``iterations`` - 1 updates of eq. 6.17 (Algorithm 2 with a fixed count, as
    :func:`roboturb_ik.closure.integrate_step` with ``iterations``). Diverging runs (closure
    error above 1e3, not finite, or N_s singular) report inf.
    """
    dt = model.data['study']['dt']
    qa = fourbar_primary_path(model)
    runs = [(K, it) for K in gains for it in iterations]
    ke_dt = np.array([K * dt for K, _ in runs])    # the sweep deliberately crosses K dt = 2
    count = np.array([it for _, it in runs])
    q0 = model_q0(model)
    net = KinematicNetwork(model.joints, model.root, q0, lam=3)
    part = Partition(net, ['A'])
    q = np.tile(q0, (len(runs), 1))
    ev = net.evaluate(q)
    worst = np.zeros(len(runs))
    alive = np.ones(len(runs), dtype=bool)
    with np.errstate(all='ignore'):
        for k in range(1, qa.size):
            dq_p = np.zeros((len(runs), 1))
            for j in range(count.max()):
                dq_p[:, 0] = qa[k] - qa[k - 1] if j == 0 else 0.0
                moving = alive & (count > j)
                q_new, singular = _euler_steps(part, q, dq_p, ev, ke_dt)
                alive &= ~(singular & moving)
                q = np.where((moving & alive)[:, None], q_new, q)
                ev = net.evaluate(q)
            worst = np.maximum(worst, closure_norm(ev))
            alive &= np.isfinite(worst) & (worst <= 1e3)
            q[~alive] = q0               # a diverged run sits still where it cannot fail
    worst[~alive] = math.inf
    return [{'K': K, 'iterations': it, 'max_closure': float(e)}
            for (K, it), e in zip(runs, worst)]


def _euler_steps(part: Partition, q: np.ndarray, dq_p: np.ndarray, ev, ke_dt: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 6.16 for a stack of runs; where N_s is singular the run's q is kept and flagged."""
    try:
        return euler_step(part, q, dq_p, ev, ke_dt), np.zeros(len(q), dtype=bool)
    except ClosureError:
        pass
    out, singular = q.copy(), np.zeros(len(q), dtype=bool)
    for r in range(len(q)):
        ev_r = Evaluation(**{f: getattr(ev, f)[r] for f in Evaluation.__dataclass_fields__})
        try:
            out[r] = euler_step(part, q[r], dq_p[r], ev_r, ke_dt[r])
        except ClosureError:
            singular[r] = True
    return out, singular


def fourbar_stability_bound(model: Model, iterations: int = 1, lower: float = 100.0,
                            upper: float = 400.0, tol: float = 0.05, per_round: int = 15
                            ) -> float:
    """The largest gain K (1/s) whose run stays bounded (max closure < 1e-3) over the path of
    Fig. 6.4, to ``tol``, between a stable ``lower`` and an unstable ``upper``: each round runs
    ``per_round`` gains spread between the two at once and keeps the last stable one and the
    first unstable one after it.
    """
    def stable(gains) -> np.ndarray:
        e = np.array([r['max_closure'] for r in fourbar_sweep(model, gains, [iterations])])
        return np.isfinite(e) & (e < 1e-3)

    if not np.array_equal(stable([lower, upper]), [True, False]):
        raise ValueError(f'the bound is not between K = {lower} and {upper}')
    while upper - lower > tol:
        gains = np.linspace(lower, upper, per_round + 2)[1:-1]
        ok = stable(gains)
        first = int(np.argmin(ok)) if not ok.all() else len(gains)
        lower = gains[first - 1] if first > 0 else lower
        upper = gains[first] if first < len(gains) else upper
    return float(lower)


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
