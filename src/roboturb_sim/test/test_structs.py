"""The driver's bundles passed by reference (roboturb_sim.structs): an arm's Python arrays
are the ones its compiled dynamics read, and a control loop writes into its caller's arrays.
"""

import numpy as np
import pytest

from roboturb_sim.control_loop import EQ_3_17, run_steps
from roboturb_sim.dynamics import rnea, roboturb_dynamics
from roboturb_sim.guard import empty_watch
from roboturb_sim.loop_status import RUNNING, new_loop
from roboturb_sim.trajectory_plan import hold_plan

Q = np.array([0.1, 0.3, -0.4, 0.8, 0.2, -0.5, 0.1])


def test_an_arms_python_arrays_are_the_ones_its_dynamics_read():
    model = roboturb_dynamics()
    arm = model.arrays()
    zero = np.zeros(7)
    gravity = rnea(arm, Q, zero, zero)
    arm.mass *= 2.0          # gravity's torques (seed 000, eq. 2.29) are linear in the masses
    np.testing.assert_allclose(rnea(arm, Q, zero, zero), 2.0 * gravity, rtol=1e-12, atol=1e-12)
    assert np.any(np.abs(gravity) > 1.0)


def _loop_arrays(n=7):
    law = (np.full(n, 100.0), np.full(n, 20.0), np.ones(n), np.zeros(n))
    limits = (np.full(n, -10.0), np.full(n, 10.0), np.full(n, 10.0), np.full(n, 1e4),
              np.full(n, 1.0))
    out = (np.zeros(n), np.zeros(n), np.zeros(3), np.zeros(5))
    guard = (np.array([0.0, np.inf, -1.0, 0.0]), np.zeros(0))
    return law, limits, out, guard


def test_a_control_loop_writes_its_callers_arrays():
    model = roboturb_dynamics()
    plan = hold_plan(Q, 0.0, 1.0)
    law, limits, out, guard = _loop_arrays()
    loop = new_loop((plan.times, plan.coeffs, plan.final), EQ_3_17, False, law, limits, out,
                    None, guard)
    q, qd = Q.copy(), np.zeros(7)
    qd[0] = 0.01                                        # the rail moving at 10 mm/s
    status, steps, t = run_steps((1, 1e-3, 0.0), (q, qd), loop, model.arrays(), model.arrays(),
                                 empty_watch())
    assert (status, steps, t) == (RUNNING, 1, 1e-3)
    # on the reference's position, the linearizing law (eq. 3.17) commands v = -Kd qd
    v = -20.0 * np.array([0.01, 0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(out[0], rnea(model.arrays(), Q, 0.01 * np.eye(7)[0], v),
                               rtol=1e-12, atol=1e-9)
    # the caller's state moved in place: under a torque held over the step the rail
    # accelerates at v[0] (eq. 3.17), so it moves by qd dt + v dt^2 / 2
    assert abs(q[0] - Q[0] - (0.01e-3 + 0.5 * v[0] * 1e-6)) < 1e-11
    assert abs(qd[0] - (0.01 + v[0] * 1e-3)) < 1e-8


def test_a_loop_refuses_an_output_it_could_not_write_in_place():
    law, limits, out, guard = _loop_arrays()
    plan = hold_plan(Q, 0.0, 1.0)
    u = np.zeros((7, 2))[:, 0]                                # a strided view
    with pytest.raises(ValueError, match='u must be a C-contiguous float64'):
        new_loop((plan.times, plan.coeffs, plan.final), EQ_3_17, False, law, limits,
                 (u, *out[1:]), None, guard)
