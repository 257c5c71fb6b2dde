"""Seed 001, chapter 3 against chapter 4: the classic redundancy resolutions (eq. 3.25-3.40)
and the Davies solver on one closed torch path repeated three times: joint drift per lap,
repeatability, deviation from the Davies solution, time per point.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_ik.roboturb import RoboturbIK

from .baselines import EQUATION, METHODS, ClassicIK
from .output import save_png, write_table

POINTS, LAPS = 200, 3
COLUMNS = ('method', 'equation', 'drift_per_lap', 'drift_last_lap', 'repeatability',
           'from_davies', 'max_pose_error', 'us_per_point', 'failed_at', 'reason')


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
    """The Davies solver and each chapter-3 method (studies.baselines) on the same closed
    path repeated ``laps`` times from the same start: drift per lap, repeatability, largest
    deviation from the Davies solution, microseconds per point, where a method failed.
    Returns one row per solver; ``q`` holds its joint solution. The methods solve the 6-D
    pose, so the Davies solver does too (``torch_axis_free`` off).
    """
    if ik.settings.torch_axis_free:
        ik = RoboturbIK(ik.model, replace(ik.settings, torch_axis_free=False))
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
