"""The thesis's chapter-7 figures (seed 001, §7.2-7.3) beside the chapter-7 stage's: what the
summary's ``chapter7`` section and the README's table give, each difference with its reason.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from roboturb_msgs_py.figure_files import write_figure_png  # noqa: E402

# seed 001: §7.2.1 (92 contour points at 20 mm/s), §7.3.1.2 (2295 points for layer 1), §7.3
# ("collision control from the 7th bead"), Fig. 7.10 (the rail from 20 to -80 mm/s at the
# discontinuity on the contour), §7.4 (joint 2 unchanged)
THESIS = {'points': {'contour': 92, 'layer_1': 2295},
          'collision_starts_at_bead': 7,
          'rail_velocity_at_activation_m_s': {'contour': [0.020, -0.080], 'layer_1': None},
          'joint_2_change': 'none ("praticamente igual com ou sem controle de colisão")'}

WHY = {
    'points': 'sampling: the thesis does not give its rule; here the chord rule (delta = 0.1 mm, '
              'steps of at most 4 mm) samples welds, returns, transits and dwells',
    'collision_starts_at_bead': 'a reconstruction: the thesis gives no wall position; '
                                'config/scene_chapter7.yaml places the wall, once, as data, '
                                'between the free elbow before and at the 7th bead',
    'rail_velocity_at_activation_m_s': "the rail's velocity on the step before the switch and "
                                       'the one farthest from it while the elbow is held (step '
                                       'displacement over step time, in the published, retimed '
                                       'trajectory). Held, the rail moves at its free velocity '
                                       "less the elbow's free approach speed over sigma, the "
                                       "elbow's distance per metre of the rail's self-motion "
                                       '(rail_reversal): on the contour the elbow approaches '
                                       'the wall slower than the torch moves, so the rail only '
                                       "stops; the thesis's 20 -> -80 mm/s needs an approach "
                                       'of sigma x 100 mm/s, which layer 1 has (the same sharp '
                                       'reversal there). The thesis gives neither its wall nor '
                                       'its postures',
    'loops_cut': "the stage plans without the channel's smoothing (curvature_window and "
                 "smooth_window 0): the offsets grow the scan's wiggles into loops, which "
                 '§2.5 cuts',
    'joint_2_max_change_rad': 'the wall is vertical (normal along the rail): the tool height '
                              'fixes joint 2 alone, as §7.4 explains',
}


def rail_at_activation(t: np.ndarray, q_1: np.ndarray, mode: np.ndarray) -> Optional[list]:
    """[the rail's velocity on the step before the first switch into collision mode, the one
    farthest from it from the step into the switch until the switch back] (m/s; each step's
    velocity is its displacement over its time, so a step belongs to one side), or None
    without a switch.
    """
    on = np.flatnonzero(np.diff(mode) > 0) + 1
    if not on.size or on[0] < 2:
        return None
    s = int(on[0])
    off = np.flatnonzero(np.diff(mode[s:]) < 0)
    end = s + int(off[0]) + 1 if off.size else len(mode)
    v = np.diff(q_1) / np.diff(t)           # step k: from point k to point k + 1
    before = float(v[s - 2])
    held = v[s - 1:end - 1]
    return [before, float(held[np.argmax(np.abs(held - before))])]


def chapter7_beside_the_thesis(s: dict) -> dict:
    """The summary's ``chapter7`` section from the chapter-7 stage's own summary ``s``."""
    def row(key, ours):
        return {'ours': ours, 'thesis': THESIS.get(key), 'why': WHY[key]}
    return {
        'folder': 'chapter7',
        'points': row('points', s['ik_points']),
        'collision_starts_at_bead': row('collision_starts_at_bead',
                                        s['collision_starts_at_bead']),
        'rail_velocity_at_activation_m_s': row('rail_velocity_at_activation_m_s',
                                               s['rail_velocity_at_activation_m_s']),
        'rail_reversal': s['rail_reversal'],
        'joint_2_max_change_rad': {'ours': s['joint_2_max_change_with_plane_rad'],
                                   'thesis': THESIS['joint_2_change'],
                                   'why': WHY['joint_2_max_change_rad']},
        'loops_cut': {'ours': s['planner'].get('path_loops_cut'),
                      'points_cut': s['loops_cut_points'], 'figure': 'chapter7/loops_cut.png',
                      'thesis': 'removed where they formed (§2.5, Figs. 2.17, 2.20, 2.22)',
                      'why': WHY['loops_cut']},
        'collision_share_pct': s['collision_share_pct'],
        'min_elbow_distance_m': s['min_elbow_distance_m'],
        'distmin_m': s['distmin_m'],
        'velocity_jump_at_activation': s['activation_jump']['abrupt'],
    }


def rail_reversal(t: np.ndarray, q1_free: np.ndarray, q1_held: np.ndarray, d_free: np.ndarray,
                  d_held: np.ndarray, mode: np.ndarray, steps: int = 6
                  ) -> Optional[tuple[dict, dict]]:
    """Why the rail reverses at the abrupt switch (Fig. 7.7, 7.10), from the free and the held
    solutions of one path at the plan's times ``t`` (N,): the rail q1 (m) and the held point's
    distance to its wall d (m) along each, and the held solution's mode (N,).

    Both solutions put the torch on the same pose at every point, so they differ by the
    self-motion alone; to first order d_held - d_free = sigma (q1_held - q1_free), sigma the
    held point's distance per metre of the rail's self-motion (measured on the held points).
    Holding d constant then gives the held rail velocity q1_free' - d_free' / sigma: the jump is
    the free approach speed -d_free' over sigma. Returns (the summary: from the first held
    step on, at most ``steps`` steps while held, the predicted and the solved held velocities
    (m/s), the step before the switch;
    the series the figure draws), or None without a switch.
    """
    on = np.flatnonzero(np.diff(mode) > 0) + 1
    if not on.size or on[0] < 2:
        return None
    s = int(on[0])
    off = np.flatnonzero(np.diff(mode[s:]) < 0)          # the last held point, then free
    end = min(s + steps, s + int(off[0]) if off.size else len(t) - 1)
    if end <= s:
        return None
    held = slice(s, end + 1)
    ds = q1_held[held] - q1_free[held]
    moved = np.abs(ds) > 1e-6
    if not moved.any():
        return None
    sigma = float(np.median((d_held[held] - d_free[held])[moved] / ds[moved]))
    dt = np.diff(t)
    v_free, v_held = np.diff(q1_free) / dt, np.diff(q1_held) / dt
    approach = -np.diff(d_free) / dt
    k = np.arange(s, end)                       # steps from point k to k + 1, both held
    predicted = v_free[k] + approach[k] / sigma
    return {'first_held_point': s, 'sigma': sigma,
            'rail_before_m_s': float(v_free[s - 2]),
            'elbow_approach_m_s': float(approach[s]),
            'rail_held_predicted_m_s': predicted.tolist(),
            'rail_held_solved_m_s': v_held[k].tolist(),
            'largest_prediction_error_m_s': float(np.abs(predicted - v_held[k]).max()),
            'approach_for_the_thesis_jump_m_s': float(
                sigma * (THESIS['rail_velocity_at_activation_m_s']['contour'][1]
                          - THESIS['rail_velocity_at_activation_m_s']['contour'][0]))}, \
        {'window': (max(s - 15, 0), min(s + 15, len(t) - 1)), 't': t[:-1], 'v_free': v_free,
         'v_held': v_held, 'approach': approach}


def rail_reversal_figure(out: Path, runs: dict) -> None:
    """rail_reversal.png: per path (``runs``: name -> rail_reversal's (summary, series)), the
    rail's velocity free and held around the switch (each step at its start time), the
    prediction from the elbow's approach, and the thesis's Fig. 7.10 on the contour.
    """
    mm = 1e3
    fig, axes = plt.subplots(1, len(runs), figsize=(6 * len(runs), 4), squeeze=False)
    for ax, (name, (r, x)) in zip(axes[0], runs.items()):
        w = slice(*x['window'])
        t = x['t'][w]
        ax.plot(t, mm * x['v_free'][w], label='rail, free', lw=1)
        ax.plot(t, mm * x['v_held'][w], label='rail, held (solved)', lw=1)
        ax.plot(t, mm * x['approach'][w], label=f"{r['point']}'s free approach speed", lw=0.8,
                ls=':')
        s = r['first_held_point']
        k = np.arange(s, s + len(r['rail_held_predicted_m_s']))
        ax.plot(x['t'][k], mm * np.asarray(r['rail_held_predicted_m_s']), 'kx',
                label=f'predicted: free + approach / sigma (sigma = {r["sigma"]:.3f})')
        if name == 'contour':
            before, after = THESIS['rail_velocity_at_activation_m_s']['contour']
            ax.plot([t[0], x['t'][s]], [mm * before] * 2, 'r--', lw=0.8,
                    label='thesis, Fig. 7.10 (20 -> -80 mm/s)')
            ax.plot([x['t'][s], t[-1]], [mm * after] * 2, 'r--', lw=0.8)
        ax.axvline(x['t'][s], color='k', lw=0.5)
        ax.set(xlabel='t along the plan (s)', ylabel='velocity (mm/s)',
               title=f'{name}: the rail at the abrupt switch')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    write_figure_png(fig, out / 'rail_reversal.png', dpi=100)
