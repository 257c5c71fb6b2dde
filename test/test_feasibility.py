"""What the IK publishes is executable: for the planner settings a user may choose, the joint
trajectories stay within the velocity and acceleration limits, and the driver runs one of them
to the end without a fault (seed 001, §7; ARCHITECTURE.md, /roboturb/joint_trajectory)."""

import numpy as np
import pytest

from roboturb_description.model import (
    initial_configuration,
    limit_arrays,
    roboturb_model,
)
from roboturb_ik.plan_ik import solve_layers
from roboturb_ik.roboturb import RoboturbIK
from roboturb_planner.planner import WeldParameters, plan_weld
from roboturb_sim.arm import roboturb_arm
from roboturb_sim.blade import blade_grid
from roboturb_sim.driver import IDLE, DriverSettings

KIN = roboturb_model()
LIM = limit_arrays(KIN)
Q0 = np.array(initial_configuration(KIN))
GRID = blade_grid()


def _layer_1(direction: str, dc: float):
    plan = plan_weld(GRID, WeldParameters(path_direction=direction, dc=dc)).plan
    return solve_layers(RoboturbIK(), plan, [1], Q0)[0]


@pytest.mark.parametrize('direction', ['auto', 'u', 'v'])
@pytest.mark.parametrize('dc', [0.005, 0.012])
def test_published_trajectories_respect_the_limits(direction, dc):
    r = _layer_1(direction, dc).result
    assert np.all(np.abs(r.qd) <= LIM['velocity'] + 1e-12)
    assert np.all(np.abs(r.qdd) <= LIM['acceleration'] + 1e-12)
    assert np.all(np.diff(r.t) > 0)
    assert np.all((r.q >= LIM['lower']) & (r.q <= LIM['upper']))


def test_the_driver_runs_a_layer_across_the_blade_to_the_end():
    """path_direction v: beads across the blade, where joint_4 reached 4.3-5.2 rad/s before
    the time scaling (its limit is 4): the simulated arm now follows it without a fault."""
    sol = _layer_1('v', 0.006)
    r = sol.result
    d = roboturb_arm().driver(DriverSettings(), r.q[0])
    d.accept(KIN.joint_names, r.t, r.q, r.qd, r.qdd)
    while d.state not in (IDLE, 'fault') and d.t < r.t[-1] + 5.0:
        d.advance(1.0)
    assert d.state == IDLE, d.last_error
    assert d.max_err.max() < 0.01
