"""The thesis's chapter-7 figures (seed 001, §7.2-7.3) beside the chapter-7 stage's: what the
summary's ``chapter7`` section and the README's table give, each difference with its reason.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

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
                                       'displacement over step time). It reverses as in Fig. '
                                       "7.10, more mildly on the contour; the thesis gives "
                                       'neither its wall position nor its sampling, and the '
                                       'difference is not explained yet',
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
        'joint_2_max_change_rad': {'ours': s['joint_2_max_change_with_plane_rad'],
                                   'thesis': THESIS['joint_2_change'],
                                   'why': WHY['joint_2_max_change_rad']},
        'loops_cut': {'ours': s['planner'].get('path_loops_cut'),
                      'thesis': 'removed where they formed (§2.5, Figs. 2.17, 2.20, 2.22)',
                      'why': WHY['loops_cut']},
        'collision_share_pct': s['collision_share_pct'],
        'min_elbow_distance_m': s['min_elbow_distance_m'],
        'distmin_m': s['distmin_m'],
        'velocity_jump_at_activation': s['activation_jump']['abrupt'],
    }
