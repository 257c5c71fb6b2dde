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

from roboturb_description.transforms import rpy_matrix
from roboturb_msgs_py.layout import MAX_GRID_POINTS
from roboturb_msgs_py.params import param


@dataclass
class BladeSpec:
    """Geometry of the default blade region and crater (SI units); each field but the lobes is
    a parameter of the surface_measurement node.
    """

    length: float = param(0.30, 'region length along the blade frame x (long direction), m',
                          0.01, 5.0)
    width: float = param(0.15, 'region width along y, m', 0.01, 5.0)
    spacing: float = param(0.005, 'grid spacing of the scan, m', 1e-4, 0.1)
    r_long: float = param(1.5, 'radius of curvature along x (> 0 bends towards +z), m',
                          -100.0, 100.0)
    r_across: float = param(-0.6, 'radius of curvature along y, m', -100.0, 100.0)
    crater_depth: float = param(0.016, 'maximum depth of the crater, m', 0.0, 0.2)
    crater_lobes: list = field(default_factory=lambda: [
        # x, y, sigma_x, sigma_y, weight   (m)
        (0.000, 0.000, 0.034, 0.018, 1.00),
        (0.042, 0.008, 0.024, 0.014, 0.62),
        (-0.045, -0.010, 0.022, 0.015, 0.55),
        (0.010, -0.022, 0.018, 0.010, 0.35)])
    pits: int = param(40, 'number of small pits in the crater', 0, 10000)
    pit_depth: float = param(0.0008, 'largest pit depth, m', 0.0, 0.01)
    pit_sigma: float = param(0.0025, 'pit radius (one sigma), m', 1e-4, 0.05)
    noise: float = param(5e-5, 'laser noise, one sigma along z, m', 0.0, 0.01)
    dropout: float = param(0.0, 'fraction of interior points lost (NaN)', 0.0, 0.49)
    seed: int = param(7, 'random seed of the scan', 0, 2 ** 31 - 1)
    position: tuple = param((0.30, 0.25, -0.28), 'blade frame origin in roboturb_base, m',
                            -10.0, 10.0, 3)
    rpy: tuple = param((0.0, 0.0, float(np.pi / 2)),
                       'blade frame roll, pitch, yaw in roboturb_base (x along the rail), rad',
                       -7.0, 7.0, 3)

    def grid_shape(self) -> tuple[int, int]:
        """(rows, cols) of the scan."""
        return (int(round(self.width / self.spacing)) + 1,
                int(round(self.length / self.spacing)) + 1)

    def validate(self) -> None:
        for name in ('length', 'width', 'spacing'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f'{name} must be positive, got {v}')
        rows, cols = self.grid_shape()
        if rows * cols > MAX_GRID_POINTS:
            raise ValueError(f'spacing {self.spacing} m asks for {rows} x {cols} = '
                             f'{rows * cols} points, above the limit of {MAX_GRID_POINTS}')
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


def pit_centres(spec: BladeSpec, rng: np.random.Generator) -> np.ndarray:
    """The pits (K, 3): centre x, y (blade frame, m) and depth (m), placed at points of the scan
    grid inside the crater (drawn from ``rng`` first, so the scan and the true surface share
    them).
    """
    s = spec
    ny, nx = s.grid_shape()
    x = np.linspace(-s.length / 2, s.length / 2, nx)
    y = np.linspace(-s.width / 2, s.width / 2, ny)
    X, Y = np.meshgrid(x, y)
    fmax = _crater_max(s)
    shape = crater_shape(s, X, Y) / fmax if fmax > 0 else np.zeros_like(X)
    if not (s.pits and s.pit_depth > 0):
        return np.zeros((0, 3))
    inside = np.argwhere(shape > 0.25)
    if not len(inside):
        return np.zeros((0, 3))
    picks = inside[rng.integers(0, len(inside), s.pits)]
    a = rng.uniform(0.3, 1.0, s.pits)
    return np.column_stack([x[picks[:, 1]], y[picks[:, 0]], a * s.pit_depth])


def _crater_max(s: BladeSpec) -> float:
    # the max over a fine grid, not the samples
    fx, fy = np.meshgrid(np.linspace(-s.length / 2, s.length / 2, 601),
                         np.linspace(-s.width / 2, s.width / 2, 301))
    return float(crater_shape(s, fx, fy).max())


def blade_heights(spec: BladeSpec, X: np.ndarray, Y: np.ndarray, pits: np.ndarray
                  ) -> np.ndarray:
    """The noiseless blade z (blade frame, m) at (X, Y): the doubly curved surface minus the
    crater (its lobes scaled to the maximum depth) and the pits (from :func:`pit_centres`).
    """
    s = spec
    Z = X ** 2 / (2 * s.r_long) + Y ** 2 / (2 * s.r_across)
    fmax = _crater_max(s)
    depth = s.crater_depth * (crater_shape(s, X, Y) / fmax if fmax > 0 else np.zeros_like(X))
    for cx, cy, d in pits:
        depth += d * np.exp(-0.5 * ((X - cx) ** 2 + (Y - cy) ** 2) / s.pit_sigma ** 2)
    return Z - depth


def blade_grid(spec: Optional[BladeSpec] = None, noiseless: bool = False) -> np.ndarray:
    """The scanned grid (rows, cols, 3) in roboturb_base, m; NaN where a point dropped out."""
    s = spec or BladeSpec()
    s.validate()
    rng = np.random.default_rng(s.seed)
    ny, nx = s.grid_shape()
    x = np.linspace(-s.length / 2, s.length / 2, nx)
    y = np.linspace(-s.width / 2, s.width / 2, ny)
    X, Y = np.meshgrid(x, y)                      # rows along y, columns along x
    Z = blade_heights(s, X, Y, pit_centres(s, rng))
    if not noiseless:
        Z = Z + rng.normal(0.0, s.noise, Z.shape)
    P = np.stack([X, Y, Z], axis=-1) @ rpy_matrix(s.rpy).T + np.asarray(s.position)
    if s.dropout > 0 and not noiseless:
        lost = rng.random(X.shape) < s.dropout
        lost[0, :] = lost[-1, :] = lost[:, 0] = lost[:, -1] = False
        P[lost] = np.nan
    return P


def _check_size(path: Path, rows: int, cols: int) -> None:
    if rows < 2 or cols < 2:
        raise ValueError(f'{path}: a grid needs at least 2 x 2 points, got {rows} x {cols}')
    if rows * cols > MAX_GRID_POINTS:
        raise ValueError(f'{path}: {rows} x {cols} points, above the limit of '
                         f'{MAX_GRID_POINTS}')


def check_grid_file(path: str) -> Optional[str]:
    """The reason ``path`` cannot be replayed as a grid (checked on set), or None."""
    if not path:
        return None
    p = Path(path)
    clouds = ('.ply', '.pcd', '.xyz', '.txt')
    if p.suffix.lower() not in ('.npy', '.csv', *clouds):
        return (f'grid_file {path!r}: supported formats are .npy and .csv grids and .ply, '
                '.pcd, .xyz, .txt, .csv clouds')
    if not p.is_file():
        return f'grid_file {path!r} does not exist'
    try:
        if p.suffix == '.npy':
            load_grid(p)
        else:
            from .scan_files import check_scan_file
            check_scan_file(p)
    except (ValueError, OSError) as e:
        return str(e)
    return None


def _npy_header(path: Path) -> tuple[tuple, np.dtype, int]:
    """(shape, dtype, data offset) of an .npy file from its header alone (raises ValueError)."""
    try:
        with open(path, 'rb') as f:
            version = np.lib.format.read_magic(f)
            read = {(1, 0): np.lib.format.read_array_header_1_0,
                    (2, 0): np.lib.format.read_array_header_2_0}.get(version)
            if read is None:
                raise ValueError(f'version {version}')
            shape, fortran, dtype = read(f)
            return shape, dtype, f.tell()
    except (EOFError, ValueError, SyntaxError) as e:       # empty, truncated, not an .npy
        size = path.stat().st_size
        raise ValueError(f'{path}: not a readable .npy grid '
                         f'({"empty file" if size == 0 else e})') from None


def load_grid(path: Path) -> np.ndarray:
    """A measured grid from .npy (rows, cols, 3) or CSV with header row,col,x,y,z (metres).

    The .npy header's shape and type and the file's length are checked before its data is
    read; a CSV grid may have MAX_TEXT_BYTES.
    """
    path = Path(path)
    if path.suffix == '.npy':
        shape, dtype, offset = _npy_header(path)
        if len(shape) != 3 or shape[2] != 3:
            raise ValueError(f'{path}: expected an array of shape (rows, cols, 3), got {shape}')
        if dtype.kind not in 'fiu':
            raise ValueError(f'{path}: expected numbers, got the type {dtype}')
        _check_size(path, shape[0], shape[1])
        size = path.stat().st_size
        if size - offset < int(np.prod(shape)) * dtype.itemsize:
            raise ValueError(f'{path}: not a readable .npy grid (file ends at byte {size}, '
                             f'inside the data of {shape[0]} x {shape[1]} points)')
        try:
            P = np.load(path, allow_pickle=False)
        except (EOFError, ValueError) as e:
            raise ValueError(f'{path}: not a readable .npy grid ({e})') from None
        return _in_the_cell(path, P.astype(float))
    from .scan_files import MAX_TEXT_BYTES
    if path.stat().st_size > MAX_TEXT_BYTES:
        raise ValueError(f'{path}: {path.stat().st_size} bytes, above the '
                         f'{MAX_TEXT_BYTES // 2 ** 20} MiB a CSV grid may have (use .npy)')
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
    _check_size(path, r.max() + 1, c.max() + 1)
    P = np.full((r.max() + 1, c.max() + 1, 3), np.nan)
    P[r, c] = a[:, 2:]
    return _in_the_cell(path, P)


def _in_the_cell(path: Path, P: np.ndarray) -> np.ndarray:
    """P, unless it does not fit the cell (e.g. in millimetres): ValueError with the reason."""
    from roboturb_msgs_py.cell_scale import scale_refusal
    refusal = scale_refusal(P, 'grid')
    if refusal:
        raise ValueError(f'{path}: {refusal}')
    return P
