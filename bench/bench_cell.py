"""The cell's geometry: layer 1 of the default plan in the default scene, solved with the link
capsules it names (each end a watched point) and with the three monitored points alone; the
report's coal check per sample; the own capsule-to-mesh distance per face.

    source scripts/env.sh && python bench/bench_cell.py
"""

import dataclasses
import time

import numpy as np

from roboturb_bringup.link_clearance import coal_link_clearances
from roboturb_description.distance import clearance
from roboturb_description.model import initial_configuration, roboturb_model
from roboturb_description.scene import Mesh, load_scene
from roboturb_description.volumes import arm_volumes
from roboturb_ik.plan_ik import plan_poses
from roboturb_ik.roboturb import RoboturbIK
from roboturb_planner.planner import WeldParameters, plan_weld
from roboturb_sim.blade import blade_grid


def best_of(f, runs=5):
    best, out = np.inf, None
    for _ in range(runs):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return out, best


def main() -> None:
    plan = plan_weld(blade_grid(), WeldParameters()).plan
    rows = plan[plan['layer'] == 1]
    poses = plan_poses(rows)
    q0 = np.array(initial_configuration(roboturb_model()))
    scene = load_scene(None)
    for name, links in (('capsules', scene.links), ('points only', [])):
        ik = RoboturbIK(scene=dataclasses.replace(scene, links=links))
        ik.solve(poses[:5], rows['t'][:5], q0, layer=1)
        r, s = best_of(lambda: ik.solve(poses, rows['t'], q0, layer=1))
        print(f'layer 1 ({len(rows)} points), {name:11s} ({len(ik.points)} watched points): '
              f'{s * 1e3:6.1f} ms, held {100 * np.mean(r.active[:, 0] >= 0):.1f} %')
    model = roboturb_model()
    caps = arm_volumes(model)
    _, s = best_of(lambda: coal_link_clearances(model, caps, scene, r.q), 3)
    print(f'coal check: {len(caps)} capsules x {len(scene.obstacles)} walls: '
          f'{s / len(r.q) * 1e6:.0f} us per sample')
    x, y = np.meshgrid(np.linspace(-0.5, 0.5, 41), np.linspace(-0.5, 0.5, 41))
    V = np.stack([x, y, 0.2 + 0.05 * np.sin(3 * x)], -1).reshape(-1, 3)
    corners = [i * 41 + j for i in range(40) for j in range(40)]
    F = np.array([[a, a + 41, a + 1] for a in corners]
                 + [[a + 1, a + 41, a + 42] for a in corners])
    mesh = Mesh('sheet', '', V, F)
    A = np.random.default_rng(0).uniform(-0.3, 0.3, (100, 3))
    _, s = best_of(lambda: clearance(A, A + 0.1, 0.02, mesh), 3)
    print(f'own capsule-to-mesh distance: {len(F)} faces: {s / len(A) * 1e3:.2f} ms per capsule '
          f'({s / len(A) / len(F) * 1e9:.0f} ns per face)')


if __name__ == '__main__':
    main()
