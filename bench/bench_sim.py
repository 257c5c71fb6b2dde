"""Driver benchmark: median microseconds per control step (reference interpolation,
linearizing control, RK4 of the 7-joint Roboturb dynamics), for the 1 kHz loop; and the same
in contact with a compliant surface (the contact force in every RK4 stage), in position, hybrid
force-control and impedance mode; the free and the hybrid loop with and without the default
scene's protective stop.

    source scripts/env.sh && python bench/bench_sim.py
"""

import time

import numpy as np

from roboturb_sim.arm import roboturb_arm
from roboturb_sim.driver import DriverSettings


def main() -> None:
    arm = roboturb_arm()
    kin, q0 = arm.kin, arm.q0
    d = arm.driver(DriverSettings())
    t = np.linspace(0.5, 20.0, 400)
    s = (t - t[0]) / (t[-1] - t[0])
    b = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    db = (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / (t[-1] - t[0])
    off = 0.2 * np.array([0.5, 0.3, -1, 1, 0.8, -0.6, 1])
    d.accept(kin.joint_names, t, q0 + b[:, None] * off, db[:, None] * off, None)
    d.advance(0.1)
    per = []
    for _ in range(15):
        t0 = time.perf_counter()
        d.advance(1.0)                    # 1000 control steps
        per.append((time.perf_counter() - t0) / 1000 * 1e6)
    print(f'control step (7 joints, RK4, linearizing): median {np.median(per):.1f} us, '
          f'min {min(per):.1f} us; 1 kHz real time uses {np.median(per) / 10:.1f} % of a core')
    tool = kin.T_tool[:3, 3]
    for mode in ('position', 'hybrid', 'impedance'):
        # a plane 0.5 mm beyond the tip along the torch axis: the tool in contact at 5 N
        from roboturb_sim.operational import link_frames, tool_position
        plant = arm.plant
        R, _ = link_frames(plant, q0)
        z = R[-1] @ kin.T_tool[:3, :3] @ np.array([0.0, 0.0, 1.0])
        s = DriverSettings(surface=True, control_mode=mode,
                           surface_point=tuple(tool_position(plant, q0, tool) + 5e-4 * z),
                           surface_normal=tuple(-z))
        c = arm.driver(s)
        c.accept(c.names, [30.0], q0[None, :])    # force control acts while one executes
        c.advance(0.5)
        per = []
        for _ in range(15):
            t0 = time.perf_counter()
            c.advance(1.0)
            per.append((time.perf_counter() - t0) / 1000 * 1e6)
        print(f'control step in contact, {mode:8s}: median {np.median(per):.1f} us '
              f'(normal force {c.contact_state[4]:.2f} N)')
    _guarded(arm)


def _guarded(arm) -> None:
    """The protective stop's share: the free loop and the hybrid loop (5 N on a plane) with and
    without the default scene's guard, in turn, the arm moving (the rail 50 mm and the wrist
    0.3 rad in 30 s: the stop computes the clearance again as the points may have used up
    what was left, not at every step; at rest it would compute it once a call).
    """
    from roboturb_description.scene import load_scene
    from roboturb_sim.guard import guard_geometry
    from roboturb_sim.operational import link_frames, tool_position
    kin, q0, plant = arm.kin, arm.q0, arm.plant
    geometry = guard_geometry(load_scene(None), tool_offset=kin.T_tool[:3, 3])
    R, _ = link_frames(plant, q0)
    z = R[-1] @ kin.T_tool[:3, :3] @ np.array([0.0, 0.0, 1.0])
    plane = {'surface_point': tuple(tool_position(plant, q0, kin.T_tool[:3, 3]) + 5e-4 * z),
             'surface_normal': tuple(-z)}
    drivers = {}
    for surface in (False, True):
        for guard in (False, True):
            s = DriverSettings(surface=surface, control_mode='hybrid' if surface else 'position',
                               guard=guard, **(plane if surface else {}))
            d = arm.driver(s, geometry=geometry)
            d.accept(d.names, [30.0], (q0 + np.r_[0.05, 0, 0, 0, 0, 0, 0.3])[None, :])
            d.advance(0.2)
            drivers[surface, guard] = (d, [])
    for _ in range(12):
        for d, per in drivers.values():
            t0 = time.perf_counter()
            d.advance(0.25)
            per.append((time.perf_counter() - t0) / 250 * 1e6)
    for (surface, guard), (d, per) in drivers.items():
        print(f"control step {'in contact, hybrid' if surface else 'free':18s} guard "
              f"{'on ' if guard else 'off'}: median {np.median(per):.1f} us ({d.state})")


if __name__ == '__main__':
    main()
