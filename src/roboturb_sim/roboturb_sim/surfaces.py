"""The true surface the tool touches, as a height field (seed 002; issue: force control).

A surface is z = h(x, y) in its own frame (rotation R_base_surf, origin o), sampled on a regular
grid (x0 + j dx, y0 + i dy; rows along y, as our grids everywhere) and interpolated bilinearly;
outside the grid the edge cells extend linearly. The penetration of a point p is the height of
the surface above it along the local normal, (h - z) / sqrt(1 + h_x^2 + h_y^2) (exact for a
plane, first order in the curvature elsewhere), and the normal n = (-h_x, -h_y, 1) / norm points
out of the material. Two surfaces are built here:

* :func:`plane_field`: a plane (point, normal), a 2 x 2 field;
* :func:`blade_field`: the embedded default blade with its crater and pits, noiseless (what the
  scanner measured, without its noise), moved ``offset`` m along its normal: the true blade of a
  real cell is not where the scan put it.

The compiled :func:`field_depth` is what the driver's contact loop calls.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from roboturb_description.jit import kernel
from roboturb_description.transforms import rpy_matrix

from .blade import BladeSpec, blade_heights, pit_centres


@kernel
def field_depth(geo, H, p):
    """(penetration of p (m, > 0 inside the material), unit normal out of the material (3,),
    base frame) for the height field geo = [R_base_surf row-major (9), o (3), x0, y0, dx, dy],
    heights H (rows, cols).
    """
    d = p - geo[9:12]
    x = geo[0] * d[0] + geo[3] * d[1] + geo[6] * d[2]     # R^T (p - o)
    y = geo[1] * d[0] + geo[4] * d[1] + geo[7] * d[2]
    z = geo[2] * d[0] + geo[5] * d[1] + geo[8] * d[2]
    rows, cols = H.shape
    u = (x - geo[12]) / geo[14]
    v = (y - geo[13]) / geo[15]
    j = min(max(int(np.floor(u)), 0), cols - 2)
    i = min(max(int(np.floor(v)), 0), rows - 2)
    a, b = u - j, v - i
    h00, h01, h10, h11 = H[i, j], H[i, j + 1], H[i + 1, j], H[i + 1, j + 1]
    h = (1 - b) * ((1 - a) * h00 + a * h01) + b * ((1 - a) * h10 + a * h11)
    hx = ((1 - b) * (h01 - h00) + b * (h11 - h10)) / geo[14]
    hy = ((1 - a) * (h10 - h00) + a * (h11 - h01)) / geo[15]
    s = np.sqrt(1.0 + hx * hx + hy * hy)
    n = np.empty(3)
    for k in range(3):                                    # R (-hx, -hy, 1) / s
        n[k] = (-hx * geo[3 * k] - hy * geo[3 * k + 1] + geo[3 * k + 2]) / s
    return (h - z) / s, n


@dataclass
class HeightField:
    """z = H[i, j] at (x0 + j dx, y0 + i dy) in the frame (R_base_surf, origin); metres."""

    R_base_surf: np.ndarray
    origin: np.ndarray
    x0: float
    y0: float
    dx: float
    dy: float
    H: np.ndarray

    def __post_init__(self) -> None:
        self.R_base_surf = np.asarray(self.R_base_surf, float).reshape(3, 3)
        self.origin = np.asarray(self.origin, float).reshape(3)
        self.H = np.ascontiguousarray(self.H, dtype=float)
        if self.H.ndim != 2 or min(self.H.shape) < 2:
            raise ValueError(f'heights must be (rows >= 2, cols >= 2), got {self.H.shape}')
        if not np.isfinite(self.H).all():
            k = int(np.flatnonzero(~np.isfinite(self.H.ravel()))[0])
            raise ValueError(f'height {divmod(k, self.H.shape[1])} (row, col) is not finite')
        if not (self.dx > 0 and self.dy > 0):
            raise ValueError(f'grid steps must be positive, got dx={self.dx}, dy={self.dy}')
        if abs(np.linalg.det(self.R_base_surf) - 1.0) > 1e-6:
            raise ValueError('R_base_surf must be a rotation matrix')

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(geo (16,), H) for :func:`field_depth`."""
        geo = np.concatenate([self.R_base_surf.ravel(), self.origin,
                              [self.x0, self.y0, self.dx, self.dy]])
        return geo, self.H

    def depth_and_normal(self, p: np.ndarray) -> tuple[float, np.ndarray]:
        geo, H = self.arrays()
        depth, n = field_depth(geo, H, np.asarray(p, float).reshape(3))
        return float(depth), n

    def signed_distance(self, p: np.ndarray) -> float:
        """Distance of p above the surface (negative inside the material), m."""
        return -self.depth_and_normal(p)[0]

    def normal_at(self, p: np.ndarray) -> np.ndarray:
        return self.depth_and_normal(p)[1]

    def depths(self, points: np.ndarray) -> np.ndarray:
        """Penetration (N,) of points (N, 3) (vectorized, same interpolation)."""
        geo, H = self.arrays()
        return np.array([field_depth(geo, H, p)[0] for p in np.asarray(points, float)])


def frame_from_normal(normal: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is the unit ``normal`` (x chosen away from it)."""
    n = np.asarray(normal, float).reshape(3)
    norm = np.linalg.norm(n)
    if not np.isfinite(n).all() or norm < 1e-12:
        raise ValueError(f'normal must be a finite non-zero 3-vector, got {n}')
    z = n / norm
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def plane_field(point: np.ndarray, normal: np.ndarray, half_size: float = 10.0) -> HeightField:
    """The plane through ``point`` with ``normal`` (out of the material) as a 2 x 2 field."""
    return HeightField(frame_from_normal(normal), point, -half_size, -half_size,
                       2 * half_size, 2 * half_size, np.zeros((2, 2)))


def blade_field(spec: Optional[BladeSpec] = None, offset: float = 0.0,
                spacing: float = 1e-3) -> HeightField:
    """The blade the scanner measured (noiseless, with crater and the same pits) sampled every
    ``spacing`` m in its frame, moved ``offset`` m along its local normal (positive: out of the
    material, towards the tool).
    """
    s = spec or BladeSpec()
    s.validate()
    pits = pit_centres(s, np.random.default_rng(s.seed))    # the scan's own pits
    x = np.linspace(-s.length / 2, s.length / 2, int(round(s.length / spacing)) + 1)
    y = np.linspace(-s.width / 2, s.width / 2, int(round(s.width / spacing)) + 1)
    X, Y = np.meshgrid(x, y)
    H = blade_heights(s, X, Y, pits)
    gy, gx = np.gradient(H, y, x)
    H = H + offset * np.sqrt(1.0 + gx ** 2 + gy ** 2)
    return HeightField(rpy_matrix(s.rpy), s.position, float(x[0]), float(y[0]),
                       float(x[1] - x[0]), float(y[1] - y[0]), H)
