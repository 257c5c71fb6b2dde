"""Seed 001, Fig. 6.4: the four-bar's largest closure error against the error-control gain K
and the iterations per step (§6.3.1, eq. 6.16-6.18), on the seed's four-bar (a1 = a3 = 0.5,
a2 = a4 = 1.0 m: a parallelogram, where plain Euler is already exact) and on a general one
(coupler 0.8 m), and the gain beyond which the correction diverges.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_ik.models import load_study_model
from roboturb_ik.studies import fourbar_stability_bound, fourbar_sweep

from .output import save_png, write_table

GAINS = (1, 5, 10, 25, 50, 75, 90, 100, 110, 125, 150, 175, 190, 199, 210, 250)
ITERATIONS = (1, 2, 3, 4)
MODELS = (('fourbar', "the seed's four-bar (a parallelogram: Euler exact)"),
          ('fourbar_general', 'general four-bar (coupler 0.8 m)'))


def run(out: Path) -> dict:
    """Write Fig. 6.4 for both four-bars (PNG, CSV); return best gains and bounds."""
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {}
    rows = []
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for ax, (name, label) in zip(axes, MODELS):
        model = load_study_model(name)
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
