"""IK benchmark: microseconds per waypoint of the Davies solver (free and collision modes,
closure control included) side by side with the classic baselines on the same path; and the
four-bar gain sweep of seed 001, Fig. 6.4.

    source scripts/env.sh && python bench/bench_ik.py
"""

import time

import numpy as np

from roboturb_ik.baselines import ClassicIK
from roboturb_ik.models import load_study_model
from roboturb_ik.roboturb import (
    MODE_COLLISION,
    MODE_FREE,
    RoboturbIK,
    SolverSettings,
    plane_for_bead,
)
from roboturb_ik.studies import fourbar_sweep, serpentine_poses


def stats(ns: np.ndarray) -> str:
    us = ns / 1e3
    return f'median {np.median(us):6.1f} us  p95 {np.percentile(us, 95):6.1f} us  (n={us.size})'


def main() -> None:
    ik = RoboturbIK()
    q0 = np.array(ik.model.data['initial'])
    # 15 beads of 0.3 m at 2 mm: 2250 points, about the thesis's 2295-point first layer.
    poses, t, bead = serpentine_poses(ik.tool_pose(q0), beads=15, dx=0.004)
    ik.solve(poses[:5], t[:5], q0)                       # load the compiled kernel
    best = None
    for _ in range(5):
        t0 = time.perf_counter()
        free = ik.solve(poses, t, q0)
        wall = time.perf_counter() - t0
        best = wall if best is None else min(best, wall)
    print(f'path: {len(t)} points, {bead.max()} beads')
    print(f'Davies, free:      {stats(free.step_ns[1:])}  closure {free.max_closure:.1e}  '
          f'layer {best * 1e3:.0f} ms')
    elbow = np.array([ik.elbow_point(q) for q in free.q])
    plane = plane_for_bead(elbow, bead, 7, [-1.0, 0.0, 0.0], ik.settings.distmin)
    cik = RoboturbIK(plane=plane)
    coll = cik.solve(poses, t, free.q[0])
    coll = cik.solve(poses, t, free.q[0])
    on = coll.mode[1:] == MODE_COLLISION
    print(f'Davies, collision: {stats(coll.step_ns[1:][on])}  closure {coll.max_closure:.1e}  '
          f'min elbow distance {np.nanmin(coll.elbow_distance):.6f} m (Distmin '
          f'{cik.settings.distmin})')
    print(f'  same run, free points: {stats(coll.step_ns[1:][coll.mode[1:] == MODE_FREE])}; '
          f'collision from point {coll.switches[0][0]} (bead {bead[coll.switches[0][0]]})')
    # the channel: two walls (a band across the rail 2 cm inside the free elbow's lowest rail
    # position, and a ceiling 0.1 m over its highest point) and three monitored points, smooth
    # activation (the default)
    from roboturb_description.scene import MonitoredPoint, Plane, Scene
    band_y = elbow[:, 1].min() + 0.02 - ik.settings.distmin
    scene = Scene(ik.settings.distmin,
                  [Plane('band', [0.0, band_y, 0.0], [0, 1, 0]),
                   Plane('ceiling', [0.0, 0.0, elbow[:, 2].max() + 0.1], [0, 0, -1])],
                  [MonitoredPoint('elbow', 'arm', np.array([0.15, 0.0, 0.0])),
                   MonitoredPoint('wrist_centre', 'wrist_1', np.zeros(3)),
                   MonitoredPoint('torch_body', 'wrist_3', np.array([0.0, 0.0, -0.15]))])
    chik = RoboturbIK(scene=scene)
    chan = chik.solve(poses, t, free.q[0])
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        chan = chik.solve(poses, t, free.q[0])
        runs.append(time.perf_counter() - t0)
    ratio = np.median(chan.step_ns[1:]) / np.median(free.step_ns[1:])
    print(f'Davies, channel (2 walls, 3 points): {stats(chan.step_ns[1:])}  layer '
          f'{min(runs) * 1e3:.0f} ms  closure {chan.max_closure:.1e}  held '
          f'{100 * np.mean(chan.active[:, 0] >= 0):.0f} % of points; median per waypoint '
          f'{ratio:.2f}x free mode; whole layer with the look-ahead pass of smooth '
          f'activation {min(runs) / best:.2f}x free mode')
    abik = RoboturbIK(scene=scene, settings=SolverSettings(smooth_activation=False))
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        abik.solve(poses, t, free.q[0])
        runs.append(time.perf_counter() - t0)
    print(f'  same channel, abrupt switch (no look-ahead): layer {min(runs) * 1e3:.0f} ms, '
          f'{min(runs) / best:.2f}x free mode')
    from peers_ik import pinocchio_clik
    peer = None
    for _ in range(3):
        run = pinocchio_clik(ik.model, poses, free.q[:, 0], free.q[0])
        if run is None:
            break
        if peer is None or np.median(run['ns']) < np.median(peer['ns']):
            peer = run
    if peer is None:
        print('Pinocchio CLIK: not installed (pip install pin), no side-by-side figure')
    else:
        ratio = np.median(free.step_ns[1:]) / np.median(peer['ns'][1:])
        print(f'Pinocchio CLIK (Python, same 7-row task, tol {ik.settings.closure.tol:g}): '
              f'{stats(peer["ns"][1:])}  iterations/pt {peer["iterations"][1:].mean():.2f}  '
              f'max |q - Davies q| {np.abs(peer["q"] - free.q).max():.1e} rad/m')
        print(f'  Davies free mode per waypoint / Pinocchio CLIK: {ratio:.2f}x (issue 13: '
              f'<= 0.15x; Pinocchio C++ is not reachable from this bench)')
    for method in ('pinv', 'dls'):
        base = ClassicIK(ik, method)
        t0 = time.perf_counter()
        r = base.solve(poses, free.q[0])
        wall = time.perf_counter() - t0
        print(f'{method:5s} baseline:    {wall / len(t) * 1e6:6.1f} us/waypoint (mean)  '
              f'iterations/pt {r.iterations.mean():.2f}  max pose error {r.max_pose_error:.1e}')
    print('\nFour-bar (fourbar_general), max closure error over the path, Fig. 6.4:')
    gains, its = [10, 50, 100, 150, 190, 210], [1, 2, 3, 4]
    table = {(r['K'], r['iterations']): r['max_closure']
             for r in fourbar_sweep(load_study_model('fourbar_general'), gains, its)}
    print('   K  ' + ''.join(f'{f"{i} it":>12s}' for i in its))
    for K in gains:
        print(f'{K:4d}  ' + ''.join(f'{table[(K, i)]:12.3e}' for i in its))


if __name__ == '__main__':
    main()
