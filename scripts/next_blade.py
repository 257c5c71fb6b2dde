"""Write the default scene's next blade, `src/roboturb_description/config/next_blade.stl`
(binary STL, m, roboturb_base), from the default blade (roboturb_sim.blade.BladeSpec):

    source scripts/env.sh && python scripts/next_blade.py

The suction side of the next blade across the channel: the default blade's surface carried
CHANNEL = 0.44 m along its normal at the region's centre, with its curvature along the rail
(r_long, the blade frame's x = the base's y). Across the rail it is straight: carried across,
the blade's r_across = -0.6 m would bring the surface down 75 mm at the carriage (x = 0), below
the shoulder joint's height (z = 0.1 m), where the rail holds the arm. Rows run along the rail
(every ROW m), two vertices across (the surface is straight there); the triangles' normals point
towards the repaired blade (-z), the free side.
"""

from pathlib import Path

import numpy as np
import trimesh

from roboturb_sim.blade import BladeSpec

CHANNEL = 0.44                      # m, between the two blades at the region's centre
ACROSS = (-0.30, 0.90)              # m, base x: from behind the carriage past the region
ALONG = (-0.35, 0.85)               # m, base y: the rail's reach about the region
ROW = 0.02                          # m between rows along the rail

OUT = Path(__file__).resolve().parents[1] / 'src/roboturb_description/config/next_blade.stl'


def next_blade(spec: BladeSpec) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3): z = z0 + CHANNEL + (y - y0)^2 / (2 r_long)."""
    if not np.allclose(spec.rpy, (0.0, 0.0, np.pi / 2)):
        raise ValueError('the next blade follows the default blade frame (x along the rail)')
    _, y0, z0 = spec.position
    y = np.linspace(*ALONG, int(round((ALONG[1] - ALONG[0]) / ROW)) + 1)
    X, Y = np.meshgrid(np.array(ACROSS), y)                 # (rows, 2)
    Z = z0 + CHANNEL + (Y - y0) ** 2 / (2 * spec.r_long)
    vertices = np.stack([X, Y, Z], -1).reshape(-1, 3)
    faces = []
    for j in range(len(y) - 1):
        a, b, c, d = 2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3   # (x0, yj) (x1, yj) (x0, yj+1) ...
        faces += [[a, c, b], [b, c, d]]                     # wound for normals towards -z
    return vertices, np.array(faces)


def main() -> None:
    vertices, faces = next_blade(BladeSpec())
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if not (mesh.face_normals[:, 2] < 0).all():
        raise RuntimeError('next blade normals must point towards -z')
    tmp = OUT.with_suffix('.stl.tmp')
    tmp.write_bytes(mesh.export(file_type='stl'))
    tmp.replace(OUT)
    print(f'{OUT}: {len(faces)} triangles')


if __name__ == '__main__':
    main()
