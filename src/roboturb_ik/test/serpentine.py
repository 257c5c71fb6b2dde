"""Test and benchmark paths for the Roboturb solver: a synthetic serpentine layer and a
collision plane placed on it as the seed's §7.3 set-up (seed 001)."""

from __future__ import annotations

import math

import numpy as np

from roboturb_description.scene import Plane


def serpentine_poses(T0: np.ndarray, beads: int = 10, length: float = 0.3, step: float = 0.002,
                     x0: float = 0.27, dx: float = 0.006, speed: float = 0.025,
                     tilt: float = 0.1
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A synthetic layer: ``beads`` passes along y (the rail) of ``length`` m, ``dx`` apart in x,
    alternating direction, a 20 mm wave in z and a +-``tilt`` rad torch tilt about y; orientation
    and height from T0. Returns poses (N, 4, 4), times at ``speed`` m/s and the bead number (1..).
    """
    poses, t, bead = [], [], []
    time = 0.0
    ys = np.arange(0.0, length, step)
    for b in range(beads):
        for y in (ys if b % 2 == 0 else ys[::-1]):
            T = T0.copy()
            T[0, 3], T[1, 3] = x0 + dx * b, 0.05 + y
            T[2, 3] += 0.02 * math.sin(6 * y)
            a = tilt * math.sin(4 * y)
            Ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0],
                           [-math.sin(a), 0, math.cos(a)]])
            T[:3, :3] = T0[:3, :3] @ Ry
            poses.append(T)
            time += step / speed
            t.append(time)
            bead.append(b + 1)
    return np.array(poses), np.array(t), np.array(bead)


def plane_for_bead(elbow: np.ndarray, bead: np.ndarray, first_bead: int, normal: np.ndarray,
                   distmin: float) -> Plane:
    """A collision plane with the given normal placed so that a free-mode solution's elbow
    points (N, 3), on beads numbered ``bead`` (N,), keep more than Distmin from it on every bead
    before ``first_bead`` and come closer than Distmin on ``first_bead`` (the seed's §7.3 set-up,
    collision control from the 7th bead).
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    h = elbow @ n
    beads = np.unique(bead)
    before = beads[beads < first_bead]
    if before.size == 0 or first_bead not in beads:
        raise ValueError(f'need beads before and at bead {first_bead}, have {beads.tolist()}')
    h_before = min(h[bead == b].min() for b in before)
    h_at = h[bead == first_bead].min()
    if not h_at < h_before:
        raise ValueError(f'the elbow does not come closer along {n.tolist()} on bead '
                         f'{first_bead} than before it')
    threshold = 0.5 * (h_before + h_at)
    return Plane('plane', (threshold - distmin) * n, n)
