"""The embedded default blade and its cavitation crater, sampled as the laser scanner would.

A doubly curved turbine-blade region (blade frame: x along the region's long direction, y across
it, z the outward normal at the centre) z = x^2 / (2 R_long) + y^2 / (2 R_across), with a
cavitation crater: an irregular depression of overlapping anisotropic lobes, scaled to the
maximum depth, plus small-scale pitting. The scanner samples an ordered grid on the blade
frame's xy (rows along y, columns along x), measures z with Gaussian noise and may drop points
(NaN). Everything is reproducible from the seed.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import numpy as np


def rpy_matrix(rpy) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@dataclass
class BladeSpec:
    """Geometry of the default blade region and crater (SI units)."""

    length: float = 0.30            # m, along the blade frame x (the long direction)
    width: float = 0.15             # m, along y
    spacing: float = 0.005          # m, grid spacing of the scan
    r_long: float = 1.5             # m, radius of curvature along x (> 0: bends towards +z)
    r_across: float = -0.6          # m, along y (< 0: bends away from +z)
    crater_depth: float = 0.016     # m, maximum depth
    crater_lobes: list = field(default_factory=lambda: [
        # x, y, sigma_x, sigma_y, weight   (m)
        (0.000, 0.000, 0.034, 0.018, 1.00),
        (0.042, 0.008, 0.024, 0.014, 0.62),
        (-0.045, -0.010, 0.022, 0.015, 0.55),
        (0.010, -0.022, 0.018, 0.010, 0.35)])
    pits: int = 40                  # small-scale pitting inside the crater
    pit_depth: float = 0.0008       # m, largest pit depth
    pit_sigma: float = 0.0025       # m
    noise: float = 5e-5             # m, laser noise (one sigma, along z)
    dropout: float = 0.0            # fraction of interior points lost (NaN)
    seed: int = 7
    position: tuple = (0.30, 0.25, -0.28)       # blade frame origin in roboturb_base, m
    rpy: tuple = (0.0, 0.0, float(np.pi / 2))   # blade frame orientation (x along the rail)

    def validate(self) -> None:
        for name in ('length', 'width', 'spacing'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f'{name} must be positive, got {v}')
        if self.spacing * 4 > min(self.length, self.width):
            raise ValueError(f'spacing {self.spacing} m gives fewer than 4 points across '
                             f'{min(self.length, self.width)} m')
        for name in ('r_long', 'r_across'):
            v = getattr(self, name)
            if not np.isfinite(v) or abs(v) < max(self.length, self.width):
                raise ValueError(f'{name} must be finite with |{name}| >= the region size, '
                                 f'got {v}')
        for name in ('crater_depth', 'noise', 'pit_depth', 'pit_sigma'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f'{name} must be >= 0, got {v}')
        if not (0.0 <= self.dropout < 0.5):
            raise ValueError(f'dropout must be in [0, 0.5), got {self.dropout}')
        if len(self.position) != 3 or len(self.rpy) != 3 or not np.all(
                np.isfinite(list(self.position) + list(self.rpy))):
            raise ValueError('position and rpy need 3 finite values each')


def crater_shape(spec: BladeSpec, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Depth profile normalised to 1 at its deepest (lobes only, no pits)."""
    f = np.zeros(np.broadcast(x, y).shape)
    for cx, cy, sx, sy, wgt in spec.crater_lobes:
        f += wgt * np.exp(-0.5 * (((x - cx) / sx) ** 2 + ((y - cy) / sy) ** 2))
    return f


def blade_grid(spec: Optional[BladeSpec] = None, noiseless: bool = False) -> np.ndarray:
    """The scanned grid (rows, cols, 3) in roboturb_base, m; NaN where a point dropped out."""
    s = spec or BladeSpec()
    s.validate()
    rng = np.random.default_rng(s.seed)
    nx = int(round(s.length / s.spacing)) + 1
    ny = int(round(s.width / s.spacing)) + 1
    x = np.linspace(-s.length / 2, s.length / 2, nx)
    y = np.linspace(-s.width / 2, s.width / 2, ny)
    X, Y = np.meshgrid(x, y)                      # rows along y, columns along x
    Z = X ** 2 / (2 * s.r_long) + Y ** 2 / (2 * s.r_across)
    # the crater: lobes scaled to the maximum depth (the max over a fine grid, not the samples)
    fx, fy = np.meshgrid(np.linspace(x[0], x[-1], 601), np.linspace(y[0], y[-1], 301))
    fmax = crater_shape(s, fx, fy).max()
    shape = crater_shape(s, X, Y) / fmax if fmax > 0 else np.zeros_like(X)
    depth = s.crater_depth * shape
    if s.pits and s.pit_depth > 0:
        inside = np.argwhere(shape > 0.25)
        if len(inside):
            picks = inside[rng.integers(0, len(inside), s.pits)]
            for (i, j), a in zip(picks, rng.uniform(0.3, 1.0, s.pits)):
                depth += a * s.pit_depth * np.exp(-0.5 * ((X - x[j]) ** 2 + (Y - y[i]) ** 2)
                                                  / s.pit_sigma ** 2)
    Z = Z - depth
    if not noiseless:
        Z = Z + rng.normal(0.0, s.noise, Z.shape)
    P = np.stack([X, Y, Z], axis=-1) @ rpy_matrix(s.rpy).T + np.asarray(s.position)
    if s.dropout > 0 and not noiseless:
        lost = rng.random(X.shape) < s.dropout
        lost[0, :] = lost[-1, :] = lost[:, 0] = lost[:, -1] = False
        P[lost] = np.nan
    return P


def load_grid(path: Path) -> np.ndarray:
    """A measured grid from .npy (rows, cols, 3) or CSV with header row,col,x,y,z (metres)."""
    path = Path(path)
    if path.suffix == '.npy':
        P = np.load(path)
        if P.ndim != 3 or P.shape[2] != 3:
            raise ValueError(f'{path}: expected an array of shape (rows, cols, 3), got {P.shape}')
        return P.astype(float)
    with open(path, newline='') as f:
        reader = csv.reader(f)
        header = [h.strip() for h in next(reader, [])]
        if header != ['row', 'col', 'x', 'y', 'z']:
            raise ValueError(f'{path}: header must be row,col,x,y,z, got {",".join(header)}')
        rows = []
        for k, rec in enumerate(reader, start=2):
            if not rec:
                continue
            if len(rec) != 5:
                raise ValueError(f'{path}: line {k} has {len(rec)} fields, expected 5')
            try:
                rows.append((int(rec[0]), int(rec[1]), float(rec[2]), float(rec[3]),
                             float(rec[4])))
            except ValueError:
                raise ValueError(f'{path}: line {k} is not row,col,x,y,z numbers') from None
    if not rows:
        raise ValueError(f'{path}: no points')
    a = np.array(rows)
    r, c = a[:, 0].astype(int), a[:, 1].astype(int)
    if r.min() < 0 or c.min() < 0:
        raise ValueError(f'{path}: negative row or column index')
    P = np.full((r.max() + 1, c.max() + 1, 3), np.nan)
    P[r, c] = a[:, 2:]
    return P
