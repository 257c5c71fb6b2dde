"""thesis.rail_reversal on a path whose held solution is built from its free one by a known
self-motion (sigma): the rail's held velocity is the free one plus the approach over sigma."""

import numpy as np
import pytest

from roboturb_bringup.thesis import rail_reversal

SIGMA, KEPT = -0.8, 0.030       # m of distance per m of rail self-motion; the held distance


def _paths(release_at=None):
    t = np.cumsum(np.r_[0.0, np.full(39, 0.05)])                 # 40 points, 50 ms apart
    q1_free = 0.1 + 0.02 * t                                     # the rail at 20 mm/s
    d_free = 0.040 - 0.015 * t - 0.01 * t ** 2                   # the point approaching
    mode = (d_free < KEPT).astype(int)
    if release_at is not None:
        mode[release_at:] = 0
    d_held = np.where(mode == 1, KEPT, d_free)
    q1_held = q1_free + (d_held - d_free) / SIGMA                # along the self-motion
    return t, q1_free, q1_held, d_free, d_held, mode


def test_the_held_rail_is_the_free_rail_plus_the_approach_over_sigma():
    t, q1_free, q1_held, d_free, d_held, mode = _paths()
    r, series = rail_reversal(t, q1_free, q1_held, d_free, d_held, mode)
    s = r['first_held_point']
    assert s == int(np.argmax(mode)) and r['sigma'] == pytest.approx(SIGMA, rel=1e-12)
    np.testing.assert_allclose(r['rail_held_predicted_m_s'], r['rail_held_solved_m_s'],
                               atol=1e-12)
    assert r['rail_before_m_s'] == pytest.approx(0.02, abs=1e-12)
    # the approach is -d_free' = 0.015 + 0.02 t over the step from point s
    assert r['elbow_approach_m_s'] == pytest.approx(0.015 + 0.01 * (t[s] + t[s + 1]), rel=1e-9)
    assert len(series['v_held']) == len(t) - 1


def test_only_held_steps_are_predicted_and_no_switch_gives_none():
    t, q1_free, q1_held, d_free, d_held, mode = _paths()
    s = int(np.argmax(mode))
    r, _ = rail_reversal(*_paths(release_at=s + 3))
    assert len(r['rail_held_predicted_m_s']) == 2                 # steps s -> s+1, s+1 -> s+2
    assert rail_reversal(t, q1_free, q1_free, d_free, d_free, np.zeros_like(mode)) is None
