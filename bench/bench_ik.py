"""IK benchmark: microseconds per waypoint of the Davies solver (free and collision modes,
closure control included) side by side with Pinocchio's CLIK and the classic baselines on the
same path; and the four-bar gain sweep of seed 001, Fig. 6.4.

    source scripts/env.sh && python bench/bench_ik.py

Per-waypoint times of the compiled runs are each run's mean (the layer is solved in stretches
of one compiled call); the whole layer adds the approach, the condition numbers of every N_s
and the results.
"""

import sys
import time
from pathlib import Path

import numpy as np
from peers_ik import pinocchio_clik, pinocchio_clik_cpp

from roboturb_bringup.studies.baselines import ClassicIK
from roboturb_bringup.studies.fourbar import fourbar_sweep
from roboturb_description.model import load_model
from roboturb_description.scene import MonitoredPoint, Plane, Scene
from roboturb_ik.roboturb import MODE_COLLISION, RoboturbIK, SolverSettings

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'roboturb_ik' / 'test'))
from serpentine import plane_for_bead, serpentine_poses  # noqa: E402  (the IK tests' paths)


def stats(ns: np.ndarray) -> str:
    us = ns / 1e3
    return f'median {np.median(us):6.1f} us  p95 {np.percentile(us, 95):6.1f} us  (n={us.size})'


def best_layer(ik: RoboturbIK, poses, t, q0, runs: int = 3):
    """(the last result, the best wall time of ``runs`` solves, s)."""
    best, result = np.inf, None
    for _ in range(runs):
        t0 = time.perf_counter()
        result = ik.solve(poses, t, q0)
        best = min(best, time.perf_counter() - t0)
    return result, best


def free_mode(ik, poses, t, q0, bead):
    ik.solve(poses[:5], t[:5], q0)                       # load the compiled kernel
    free, layer = best_layer(ik, poses, t, q0, 5)
    print(f'path: {len(t)} points, {bead.max()} beads')
    print(f'Davies, free:      {stats(free.step_ns[1:])}  closure {free.max_closure:.1e}  '
          f'layer {layer * 1e3:.0f} ms')
    return free, layer


def collision_mode(ik, poses, t, bead, free, rounds: int = 5, repeats: int = 5):
    """A plane from bead 7 on: smooth activation and the abrupt switch, in turn with free-mode
    solves (this VM's speed drifts and bursts within a run): each round, the fastest of
    ``repeats`` solves of each (by the median per point), and their ratio, collision points
    over free points; the process's CPU time of a whole layer beside the free layer's.
    """
    elbow = np.array([ik.elbow_point(q) for q in free.q])
    plane = plane_for_bead(elbow, bead, 7, [-1.0, 0.0, 0.0], ik.settings.distmin)
    solvers = {name: RoboturbIK(plane=plane,
                                settings=SolverSettings(smooth_activation=name != 'abrupt'))
               for name in ('smooth', 'abrupt')}
    ratios = {name: [] for name in solvers}
    cpu = {name: [] for name in ('free', *solvers)}
    runs = {}

    def fastest(solver, pick):
        return min((pick(solver.solve(poses, t, free.q[0])) for _ in range(repeats)),
                   key=lambda v: v[0])

    def cpu_ms(solver):
        t0 = time.process_time()
        solver.solve(poses, t, free.q[0])
        return (time.process_time() - t0) * 1e3

    for _ in range(rounds):
        base, _ = fastest(ik, lambda r: (np.median(r.step_ns[1:]), r))
        cpu['free'].append(cpu_ms(ik))
        for name, cik in solvers.items():
            held, coll = fastest(cik, lambda r: (
                np.median(r.step_ns[1:][r.mode[1:] == MODE_COLLISION]), r))
            ratios[name].append(held / base)
            runs[name] = coll
            cpu[name].append(cpu_ms(cik))
    coll = runs['smooth']
    on = coll.mode[1:] == MODE_COLLISION
    print(f'Davies, collision (smooth activation): {stats(coll.step_ns[1:][on])}  closure '
          f'{coll.max_closure:.1e}  min elbow distance {np.nanmin(coll.elbow_distance):.6f} m '
          f'(Distmin {ik.settings.distmin}); collision from point {coll.switches[0][0]} '
          f'(bead {bead[coll.switches[0][0]]})')
    for name, r in ratios.items():
        r = np.array(r)
        held = runs[name].step_ns[1:][runs[name].mode[1:] == MODE_COLLISION]
        print(f'  {name:19s} collision points {stats(held)}: {r.min():.2f}-{r.max():.2f}x '
              f'free mode (median {np.median(r):.2f}x; {rounds} rounds in turn with free '
              f'solves, each the fastest of {repeats}); layer CPU {np.median(cpu[name]):.0f} '
              f'ms (free layer {np.median(cpu["free"]):.0f} ms)')


def channel(ik, poses, t, free, layer):
    """Two walls (a band across the rail 2 cm inside the free elbow's lowest rail position, a
    ceiling 0.1 m over its highest point) and three monitored points.
    """
    elbow = np.array([ik.elbow_point(q) for q in free.q])
    band_y = elbow[:, 1].min() + 0.02 - ik.settings.distmin
    scene = Scene(ik.settings.distmin,
                  [Plane('band', [0.0, band_y, 0.0], [0, 1, 0]),
                   Plane('ceiling', [0.0, 0.0, elbow[:, 2].max() + 0.1], [0, 0, -1])],
                  [MonitoredPoint('elbow', 'arm', np.array([0.15, 0.0, 0.0])),
                   MonitoredPoint('wrist_centre', 'wrist_1', np.zeros(3)),
                   MonitoredPoint('torch_body', 'wrist_3', np.array([0.0, 0.0, -0.15]))])
    chik = RoboturbIK(scene=scene)
    chik.solve(poses, t, free.q[0])
    chan, wall = best_layer(chik, poses, t, free.q[0])
    ratio = np.median(chan.step_ns[1:]) / np.median(free.step_ns[1:])
    print(f'Davies, channel (2 walls, 3 points): {stats(chan.step_ns[1:])}  layer '
          f'{wall * 1e3:.0f} ms  closure {chan.max_closure:.1e}  held '
          f'{100 * np.mean(chan.active[:, 0] >= 0):.0f} % of points; median per waypoint '
          f'{ratio:.2f}x free mode; whole layer with the look-ahead pass of smooth '
          f'activation {wall / layer:.2f}x free mode')
    abik = RoboturbIK(scene=scene, settings=SolverSettings(smooth_activation=False))
    _, wall = best_layer(abik, poses, t, free.q[0])
    print(f'  same channel, abrupt switch (no look-ahead): layer {wall * 1e3:.0f} ms, '
          f'{wall / layer:.2f}x free mode')


def peers(ik, poses, free, layer):
    """Pinocchio's CLIK beside the Davies free mode: per waypoint, and the whole layer as
    ``solve`` returns it (``layer``: its best wall time, s) against the Python CLIK's total.
    """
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
        print(f'  Davies free mode per waypoint / Pinocchio CLIK from Python: {ratio:.2f}x '
              '(issue 13\'s bound where the C++ path is not reachable: <= 0.15x)')
        total = peer['ns'].sum() / 1e9
        print(f'  the whole Davies layer (solve: approach, records, condition numbers) '
              f'{layer * 1e3:.0f} ms / the Python CLIK\'s {total * 1e3:.0f} ms: '
              f'{layer / total:.2f}x (issue 24\'s bound: <= 0.2x)')
    cpp_vs_davies(ik, poses, free)
    for method in ('pinv', 'dls'):
        base = ClassicIK(ik, method)
        t0 = time.perf_counter()
        r = base.solve(poses, free.q[0])
        wall = time.perf_counter() - t0
        print(f'{method:5s} baseline:    {wall / len(poses) * 1e6:6.1f} us/waypoint (mean)  '
              f'iterations/pt {r.iterations.mean():.2f}  max pose error {r.max_pose_error:.1e}')


def cpp_vs_davies(ik, poses, free, rounds: int = 5, repeats: int = 10) -> None:
    """Pinocchio's CLIK in C++ (peers_ik_clik.cpp) and the Davies free mode in turn: each round
    the fastest of ``repeats`` solves of the path for each (this VM's speed drifts and bursts
    within seconds); the ratio of those per-waypoint means, round by round.
    """
    t = free.t
    ratios, peer_us, ours_us = [], [], []
    for _ in range(rounds):
        peer = pinocchio_clik_cpp(ik.model, poses, free.q[:, 0], free.q[0], repeats=repeats)
        if peer is None:
            print('Pinocchio CLIK in C++: needs pin, cmeel-eigen (requirements-bench.txt) and g++')
            return
        ours = min(ik.solve(poses, t, free.q[0]).step_ns[1:].mean() for _ in range(repeats))
        peer_us.append(peer['ns'][1:].mean() / 1e3)
        ours_us.append(ours / 1e3)
        ratios.append(ours_us[-1] / peer_us[-1])
    r = np.array(ratios)
    print(f'Pinocchio CLIK in C++ (-O3 -march=native, same task and tol): '
          f'{min(peer_us):.2f}-{max(peer_us):.2f} us/waypoint (mean), iterations/pt '
          f'{peer["iterations"][1:].mean():.2f}, max |q - Davies q| '
          f'{np.abs(peer["q"] - free.q).max():.1e}; Davies '
          f'{min(ours_us):.2f}-{max(ours_us):.2f} us')
    print(f'  Davies free mode / Pinocchio C++ per waypoint: {r.min():.2f}-{r.max():.2f}x '
          f'(median {np.median(r):.2f}x; {rounds} rounds in turn, each the fastest of '
          f'{repeats} solves; issue 13: <= 1.5x)')


def fourbar() -> None:
    print('\nFour-bar (fourbar_general), max closure error over the path, Fig. 6.4:')
    gains, its = [10, 50, 100, 150, 190, 210], [1, 2, 3, 4]
    table = {(r['K'], r['iterations']): r['max_closure']
             for r in fourbar_sweep(load_model('fourbar_general'), gains, its)}
    print('   K  ' + ''.join(f'{f"{i} it":>12s}' for i in its))
    for K in gains:
        print(f'{K:4d}  ' + ''.join(f'{table[(K, i)]:12.3e}' for i in its))


def main() -> None:
    ik = RoboturbIK()
    q0 = np.array(ik.model.data['initial'])
    # 15 beads of 0.3 m at 2 mm: 2250 points, about the thesis's 2295-point first layer.
    poses, t, bead = serpentine_poses(ik.tool_pose(q0), beads=15, dx=0.004)
    free, layer = free_mode(ik, poses, t, q0, bead)
    collision_mode(ik, poses, t, bead, free)
    channel(ik, poses, t, free, layer)
    peers(ik, poses, free, layer)
    fourbar()


if __name__ == '__main__':
    main()
