"""The contact passes' clock (roboturb_bringup.contact_pass.sim_clock): wall stamps to the
simulated time from the pass's origin, which the driver reports, whatever the acceptance's delay.
"""

import numpy as np

from roboturb_bringup.contact_pass import sim_clock


def _clock(published, accepted, origin, rate, reports=6):
    """Driver reports: idle before the acceptance, then at 1 Hz while the simulation runs at
    ``rate`` simulated s per wall s (under load, slower than the time scale)."""
    clock = [(published - 0.4, 100.0, 'idle', float('nan'))]
    for k in range(reports):
        w = accepted + 0.003 + k
        clock.append((w, origin + (w - accepted) * rate, 'executing', origin))
    return clock


def test_the_origin_is_the_drivers_report_not_the_publication():
    published, accepted, origin = 1000.0, 1000.9, 112.5      # accepted 0.9 s late
    clock = _clock(published, accepted, origin, rate=7.5)
    sim = sim_clock(clock, published, time_scale=10.0)
    walls = np.array([c[0] for c in clock[1:]])
    expected = np.array([c[1] for c in clock[1:]]) - origin
    np.testing.assert_allclose(sim(walls), expected, rtol=0, atol=1e-9)
    # between reports, the same rate; after the last one, the time scale
    np.testing.assert_allclose(sim(walls[1] + 0.5), expected[1] + 0.5 * 7.5, atol=1e-9)
    np.testing.assert_allclose(sim(walls[-1] + 2.0), expected[-1] + 20.0, atol=1e-9)


def test_a_pass_never_accepted_maps_the_wall_clock_from_the_publication():
    clock = [(999.0, 100.0, 'idle', float('nan')), (1001.0, 120.0, 'idle', float('nan'))]
    sim = sim_clock(clock, 1000.0, time_scale=4.0)
    np.testing.assert_allclose(sim(np.array([1000.0, 1002.5])), [0.0, 10.0])
