"""The driver's guard: how long the check of a commanded trajectory takes (limits along the
interpolated motion, 1 mm sampling, every monitored point against every wall of the default
scene), for a 100 000-point trajectory and for the default plan's layer 1 as the IK times it.

    source scripts/env.sh && python bench/bench_guard.py [--rounds 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from roboturb_description.model import limit_arrays, park_configuration, roboturb_model
from roboturb_description.scene import load_scene
from roboturb_msgs_py.interpolation import trajectory_segments
from roboturb_sim.driver import DriverSettings
from roboturb_sim.dynamics import roboturb_dynamics
from roboturb_sim.guard import check_motion, guard_geometry


def _long_trajectory(n: int = 100_000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A slow joint-space line from the park posture over 1000 s (as test_safety's)."""
    q0 = np.array(park_configuration(roboturb_model()))
    goal = q0 + np.array([0.05, 0.0, 0.1, -0.1, 0.1, 0.0, 0.1])
    t = np.linspace(1000.0 / n, 1000.0, n)
    q = q0 + (goal - q0) * (t / 1000.0)[:, None]
    v = np.gradient(q, t, axis=0)
    v[-1] = 0.0
    return t, q, v


def _layer_1() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The default plan's layer 1 solved in the default scene (the IK as the node runs it)."""
    from roboturb_ik.plan_ik import solve_layers
    from roboturb_ik.roboturb import RoboturbIK
    from roboturb_planner.planner import plan_weld
    from roboturb_sim.blade import blade_grid
    plan = plan_weld(blade_grid()).plan
    ik = RoboturbIK(scene=load_scene(None))
    sol = solve_layers(ik, plan, [1], np.array(roboturb_model().data['initial'], float))[0]
    r = sol.result
    return r.t, r.q, r.qd, r.qdd


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--rounds', type=int, default=5)
    a = ap.parse_args()
    kin = roboturb_model()
    lim = limit_arrays(kin)
    limits = (lim['lower'], lim['upper'], lim['velocity'], lim['acceleration'])
    scene = load_scene(None)
    geometry = guard_geometry(scene, kin)
    arm = roboturb_dynamics().arrays()
    cases = {'100 000-point line': _long_trajectory(), 'default layer 1': _layer_1()}
    for name, traj in cases.items():
        t, q, v = traj[0], traj[1], traj[2]
        acc = traj[3] if len(traj) > 3 else np.zeros_like(q)
        segs, checks = [], []
        # as the driver checks it: a motion that starts nearer than the threshold (the park
        # posture is inside the band's Distmin) may not come nearer until it is clear
        _, start = check_motion(t[:2], trajectory_segments(t[:2], q[:2], v[:2], acc[:2]), arm,
                                geometry, limits, -np.inf)
        for _ in range(a.rounds):
            t0 = time.perf_counter()
            coeffs = trajectory_segments(t, q, v, acc)
            t1 = time.perf_counter()
            found, smallest = check_motion(t, coeffs, arm, geometry, limits,
                                           scene.distmin - DriverSettings().guard_tolerance,
                                           start_threshold=start - 1e-6)
            t2 = time.perf_counter()
            segs.append(t1 - t0)
            checks.append(t2 - t1)
        print(f'{name}: {len(t)} points, segments {1e3 * min(segs):.0f} ms, check '
              f'{1e3 * min(checks):.0f} ms (best of {a.rounds}; median '
              f'{1e3 * float(np.median(checks)):.0f} ms); '
              f'{"refused: " + found.reason if found else "clear"}, smallest clearance '
              f'{1e3 * smallest:.1f} mm')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
