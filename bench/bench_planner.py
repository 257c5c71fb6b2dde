"""Planner benchmark: full plan on the default grid and on grids 2x and 4x finer in each
direction (fitted scaling exponent), and the erosion boundary alone at eps = 0.1 mm and
0.01 mm (the planner's path: seeded at seed_eps = 0.1 mm; and subdivided all the way) with the
largest distance of its points from either surface, beside OCCT where it is installed.

    source scripts/env.sh && python bench/bench_planner.py
"""

import time

import numpy as np

from roboturb_planner.bezier import BezierNetwork
from roboturb_planner.coons import reference_surface
from roboturb_planner.layers import layer_boundary
from roboturb_planner.planner import WeldParameters, plan_weld
from roboturb_sim.blade import BladeSpec, blade_grid


def best_of(fn, n=3):
    out, best = None, None
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
        best = dt if best is None else min(best, dt)
    return out, best


def main() -> None:
    plan_weld(blade_grid())                       # load the compiled kernels
    sizes, times = [], []
    print(f'{"grid":>10s} {"points":>8s} {"plan s":>8s} {"layers":>6s} {"plan pts":>8s}')
    for k, spacing in enumerate((0.005, 0.0025, 0.00125)):
        G = blade_grid(BladeSpec(spacing=spacing))
        r, dt = best_of(lambda: plan_weld(G), 3 if k == 0 else 1)
        sizes.append(G.shape[0] * G.shape[1])
        times.append(dt)
        print(f'{G.shape[0]:>4d}x{G.shape[1]:<5d} {sizes[-1]:8d} {dt:8.2f} {len(r.layers):6d} '
              f'{len(r.plan):8d}')
    slope = np.polyfit(np.log(sizes), np.log(times), 1)[0]
    print(f'fitted scaling: time ~ points^{slope:.2f}')
    G = blade_grid()
    S_e, S_r = BezierNetwork.from_grid(G), reference_surface(G)
    z = np.array([0.0, 0.0, 1.0])
    p = WeldParameters()
    accuracy = {}
    # the planner's path (seed_eps 0.1 mm: a finer eps is seeded there and followed to eps),
    # and the subdivision all the way to 0.01 mm for reference
    cases = (('eps 0.10 mm', 1e-4, p.seed_eps), ('eps 0.01 mm seeded at 0.1 mm', 1e-5, p.seed_eps),
             ('eps 0.01 mm subdivided to 0.01 mm', 1e-5, 1e-5))
    for label, eps, seed_eps in cases:
        I, dt = best_of(lambda: layer_boundary(S_e, S_r, z, p.erosion_threshold, eps, seed_eps))
        pts = np.vstack([lp.xyz for lp in I.loops])
        uva = np.vstack([lp.uv for lp in I.loops])
        uvb = np.vstack([lp.uv_b for lp in I.loops])
        de = np.linalg.norm(S_e.points(*uva.T) + p.erosion_threshold * z - pts, axis=1).max()
        dr = np.linalg.norm(S_r.points(*uvb.T) - pts, axis=1).max()
        gap = max(lp.max_gap for lp in I.loops)
        print(f'boundary {label}: {dt * 1e3:7.1f} ms, {len(pts)} points in {len(I.loops)} '
              f'loops, largest step {gap * 1e3:.4f} mm, within {max(de, dr) * 1e3:.2e} mm of '
              'both surfaces')
        accuracy[label] = (dt, max(de, dr))
    from peers_boundary import occt_boundary
    peer = occt_boundary(S_e.translated(p.erosion_threshold * z).nets, S_r.nets)
    if peer is None:
        print('OCCT: not installed (pip install cadquery-ocp-novtk), no side-by-side figure')
    else:
        print(f'OCCT GeomAPI_IntSS, the same surfaces as B-splines: '
              f'{peer["time_s"] * 1e3:7.1f} ms, {peer["curves"]} curves, sampled points within '
              f'{peer["max_distance"] * 1e3:.2e} mm of the surfaces')
        for label in [c[0] for c in cases[1:]]:
            dt, dist = accuracy[label]
            print(f'  boundary {label} / OCCT: {dt / peer["time_s"]:.2f}x the '
                  f'time, {peer["max_distance"] / max(dist, 1e-300):.3g}x more accurate '
                  '(issue 13: <= 1x at >= 10x)')


if __name__ == '__main__':
    main()
