"""Seed 001, Fig. 6.4: the four-bar's largest closure error against the gain K and the
iterations per step (§6.3.1, eq. 6.16-6.18), and the gain where the correction diverges."""

import numpy as np

from roboturb_bringup.studies.fourbar import fourbar_stability_bound, fourbar_sweep
from roboturb_description.model import load_model

GENERAL = load_model('fourbar_general')  # coupler 0.8 m: a general four-bar


def test_fig_6_4_trend():
    table = fourbar_sweep(GENERAL, gains=[10, 50, 100, 150, 190, 250], iterations=[1, 2, 3, 4])
    e = {(row['K'], row['iterations']): row['max_closure'] for row in table}
    for K in (10, 50, 100, 150):                                     # falls with iterations
        assert e[(K, 1)] > e[(K, 2)] > e[(K, 3)] and e[(K, 4)] <= e[(K, 3)] * (1 + 1e-6) + 1e-15
    stable = (10, 50, 100, 150, 190)
    for it in (2, 3, 4):                                             # best at K = 1/dt = 100
        assert min(stable, key=lambda K: e[(K, it)]) == 100
    assert e[(100, 1)] <= min(e[(K, 1)] for K in stable) * (1 + 1e-9)
    assert e[(100, 2)] < 1e-10 < e[(190, 2)]                          # degrades towards K dt = 2
    for it in (1, 2, 3, 4):                                          # K dt > 2 diverges
        assert not np.isfinite(e[(250, it)]) or e[(250, it)] > 1.0


def test_fig_6_4_instability_bound_is_k_dt_2():
    """e <- (1 - K dt) e per correction: bounded up to K dt = 2, K = 200 for dt = 0.01 s (the
    seed's "about 190" is the last stable gain it tried); on the 4 s path the measured bound is
    within 2 % of it."""
    dt = GENERAL.data['study']['dt']
    bound = fourbar_stability_bound(GENERAL, iterations=2)
    assert 2 / dt <= bound < 1.02 * 2 / dt
