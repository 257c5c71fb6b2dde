"""Compile (and cache) every numba kernel once, so that no node compiles at run time.

Run by scripts/setup.sh after each build (the caches live beside the installed modules):

    python -m roboturb_bringup.warmup
"""

from __future__ import annotations

import sys
import time

import numpy as np


def warm_contract() -> None:
    from roboturb_msgs_py.finite_kernel import count_missing, set_missing_nan
    grid = np.zeros((4, 3), dtype=np.float32)
    grid[1, 0] = np.nan
    # the signatures the converters meet: float32 / float64, writable (array.array, numpy)
    # and read-only (bytes) buffers
    for flat in (grid.reshape(-1), grid.astype(np.float64).reshape(-1)):
        count_missing(flat)
        set_missing_nan(flat)
        count_missing(np.frombuffer(flat.tobytes(), dtype=flat.dtype))
    # the encoder's fused copy (into a numpy view of an array.array) through the converters
    from std_msgs.msg import Header

    from roboturb_msgs_py.grid import cloud_to_grid, grid_to_cloud
    for g in (grid, grid.astype(np.float64)):
        cloud_to_grid(grid_to_cloud(g.reshape(2, 2, 3), Header()))
        # a read-only grid (a view of bytes) is another signature of the fused copy
        grid_to_cloud(np.frombuffer(g.tobytes(), dtype=g.dtype).reshape(2, 2, 3), Header())


def warm_driver() -> None:
    from roboturb_description.scene import load_scene
    from roboturb_description.volumes import arm_volumes
    from roboturb_sim.arm import roboturb_arm
    from roboturb_sim.driver import DriverSettings, surface_arrays
    from roboturb_sim.guard import guard_geometry

    from .link_clearance import own_link_clearances
    arm = roboturb_arm()
    kin, q0 = arm.kin, arm.q0
    scene = load_scene(None)
    # first, the report's own distance of the link capsules (compiled, called from Python):
    # it compiles roboturb_description's distance kernels, which the guard and the IK's
    # collision chains share to the signature; cached within this process's first seconds,
    # the IK's process (the warm-up's longest) loads them rather than compiling them too
    own_link_clearances(kin, arm_volumes(kin), scene, q0[None, :])
    geometry = guard_geometry(scene, kin)
    # the position loop (digital and continuous) and the contact loop in both modes
    variants = [DriverSettings(continuous=False), DriverSettings(continuous=True)]
    variants += [DriverSettings(surface=True, control_mode=mode, surface_point=(0.0, 0.0, -5.0))
                 for mode in ('position', 'hybrid')]
    variants.append(DriverSettings(surface=True, surface_shape='blade'))   # surfaces kernels
    for settings in variants:
        d = arm.driver(settings, geometry=geometry)
        d.accept(kin.joint_names, [0.1, 0.2], np.stack([q0, q0]), np.zeros((2, 7)),
                 np.zeros((2, 7)))
        d.advance(0.05)
        d.advance(0.05)                                     # the brakes after the motion
        d.clearance()
        if settings.surface:
            d.tip_depth(surface_arrays(settings))           # the check before a surface


def warm_ik() -> None:
    from roboturb_ik import roboturb_kernel
    from roboturb_ik.roboturb import load_compiled
    load_compiled()
    for kernel in (roboturb_kernel.free_run, roboturb_kernel.wall_run,
                   roboturb_kernel.lookahead_run):
        if not kernel.signatures:
            raise RuntimeError(f'warm-up did not compile {kernel.__name__}')


def warm_planner() -> None:
    from roboturb_planner.planner import load_compiled
    load_compiled()


GROUPS = {'driver': warm_driver, 'ik': warm_ik, 'planner': warm_planner,
          'contract': warm_contract}          # the longest first


def _warm(names) -> None:
    for name in names:
        t0 = time.perf_counter()
        GROUPS[name]()
        print(f'[warmup] {name} kernels ready in {time.perf_counter() - t0:.1f} s', flush=True)


def _in_parallel(workers: int) -> int:
    """Each group in a process of its own, ``workers`` at a time (exit status of the worst)."""
    import subprocess
    pending, running, status = list(GROUPS), [], 0
    while pending or running:
        while pending and len(running) < workers:
            running.append(subprocess.Popen([sys.executable, '-m', 'roboturb_bringup.warmup',
                                             pending.pop(0)]))
        time.sleep(0.2)
        for p in [p for p in running if p.poll() is not None]:
            running.remove(p)
            status = max(status, p.returncode)
    return status


def main(argv=None) -> int:
    """``warmup``: every group, in parallel processes (one per core), then all of them once
    more in this process: two processes that compiled two signatures of a shared kernel may
    each have written the cache index with its own only; the second pass loads what is cached
    (seconds) and compiles what such a race lost. ``warmup NAME ...``: those groups here.
    """
    import os
    names = sys.argv[1:] if argv is None else argv
    unknown = [n for n in names if n not in GROUPS]
    if unknown:
        print(f'[warmup] unknown groups {unknown} (known: {list(GROUPS)})', file=sys.stderr)
        return 2
    if names:
        _warm(names)
        return 0
    t0 = time.perf_counter()
    status = _in_parallel(max(1, min(len(GROUPS), os.cpu_count() or 1)))
    if status:
        return status
    print(f'[warmup] compiled in parallel in {time.perf_counter() - t0:.1f} s; checking',
          flush=True)
    _warm(GROUPS)
    print(f'[warmup] done in {time.perf_counter() - t0:.1f} s', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
