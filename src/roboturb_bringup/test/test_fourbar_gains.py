"""Seed 001, Fig. 6.4: the four-bar's largest closure error against the gain K and the
iterations per step (§6.3.1, eq. 6.16-6.18), and the gain where the correction diverges."""

import math

import numpy as np

from roboturb_bringup.studies.fourbar import fourbar_primary_path, fourbar_sweep
from roboturb_description.model import load_model, model_q0
from roboturb_ik.closure import ClosureSettings, closure_norm, integrate_step
from roboturb_ik.network import KinematicNetwork, Partition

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


def test_the_runs_integrated_at_once_are_each_run_alone():
    """The sweep's stack of runs is Algorithm 2 run by run (integrate_step with a fixed
    count of updates, eq. 6.16-6.17), to the bit; beyond K dt = 2 both diverge."""
    dt = GENERAL.data['study']['dt']
    table = fourbar_sweep(GENERAL, gains=[100, 190, 250], iterations=[1, 3])
    q0 = model_q0(GENERAL)
    net = KinematicNetwork(GENERAL.joints, GENERAL.root, q0, lam=3)
    part = Partition(net, ['A'])
    qa = fourbar_primary_path(GENERAL)
    for row in table:
        settings = ClosureSettings(max_iter=row['iterations'])
        settings.ke_dt = row['K'] * dt
        q, ev, worst = q0, net.evaluate(q0), 0.0
        with np.errstate(all='ignore'):
            for k in range(1, qa.size):
                q, ev, _ = integrate_step(net, part, q, np.array([qa[k] - qa[k - 1]]), ev,
                                          settings, iterations=row['iterations'])
                worst = max(worst, closure_norm(ev))
                if not worst <= 1e3:
                    worst = math.inf
                    break
        assert row['max_closure'] == worst, row
    assert [r['max_closure'] > 1.0 for r in table] == [False] * 4 + [True] * 2
