"""Seed 001, chapter 3 against chapter 4: the classic redundancy resolutions (eq. 3.25-3.40)
and the Davies solver on one closed torch path repeated three times: joint drift per lap,
repeatability, deviation from the Davies solution, time per point.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_ik.baselines import METHODS
from roboturb_ik.roboturb import RoboturbIK
from roboturb_ik.studies import compare_on_closed_laps

from .output import save_png, write_table

POINTS, LAPS = 200, 3
COLUMNS = ('method', 'equation', 'drift_per_lap', 'drift_last_lap', 'repeatability',
           'from_davies', 'max_pose_error', 'us_per_point', 'failed_at', 'reason')


def run(out: Path) -> dict:
    """Write the comparison (PNG, CSV); return drift per lap of each method."""
    out.mkdir(parents=True, exist_ok=True)
    rows = compare_on_closed_laps(RoboturbIK(), METHODS, POINTS, LAPS)
    write_table(out / 'ch3_redundancy_closed_laps.csv', COLUMNS,
                [[r.get(c, '') for c in COLUMNS] for r in rows])
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    for r in rows:
        if len(r['q']) == 0:
            continue
        k = np.arange(len(r['q']))
        axes[0].plot(k, r['q'][:, 0], lw=0.8, label=r['method'])
        axes[1].plot(k, r['q'][:, 2], lw=0.8, label=r['method'])
    for ax, j in zip(axes[:2], (1, 3)):
        for lap in range(1, LAPS):
            ax.axvline(lap * POINTS, color='k', lw=0.5, ls=':')
        ax.set(xlabel='path point (index over 3 laps)',
               ylabel=f'joint_{j} ({"m" if j == 1 else "rad"})',
               title=f'joint_{j} over three closed laps')
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    names = [r['method'] for r in rows]
    drift = [r['drift_per_lap'] if math.isfinite(r['drift_per_lap']) else np.nan for r in rows]
    # a method that fails has no drift to draw: a stub in red beside its failure, never green
    y = np.maximum(np.nan_to_num(drift, nan=0.0), 1e-16)
    colors = ['tab:red' if not np.isfinite(d) else 'tab:green' if d < 1e-9 else 'tab:orange'
              for d in drift]
    bars = axes[2].barh(names, y, log=True, color=colors)
    for b, r in zip(bars, rows):
        if r['failed_at'] >= 0:
            why = ' (algorithmic singularity)' if 'tangent' in r['reason'] else ''
            axes[2].text(1e-15, b.get_y() + 0.3, f'fails at point {r["failed_at"]}{why}',
                         fontsize=7)
    axes[2].set(xlabel='largest joint drift from lap to lap (m or rad)',
                ylabel='method (name)',
                title='drift per lap (green < 1e-9: repeatable; red: fails)')
    axes[2].invert_yaxis()
    fig.suptitle('Seed 001, ch. 3 (eq. 3.25-3.40) vs the Davies solver (ch. 4, 6, eq. 7.1): '
                 'the same closed path, three laps', fontsize=10)
    fig.tight_layout()
    save_png(fig, out / 'ch3_redundancy_closed_laps.png')
    return {f'{r["method"]}_drift_per_lap': r['drift_per_lap'] for r in rows} | \
        {f'{r["method"]}_us_per_point': r['us_per_point'] for r in rows} | \
        {f'{r["method"]}_failed_at': r['failed_at'] for r in rows}
