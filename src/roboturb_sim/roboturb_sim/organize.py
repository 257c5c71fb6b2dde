"""Organize an unorganized scan (points (N, 3)) into the planner's ordered grid (seed 001, §2.1).

1. Region of interest: a box in roboturb_base, or automatically the region around the deepest
   deviation below a smooth fit of the whole cloud (plus a margin).
2. Parameterization: the best-fit plane of the region (principal axes; its first axis the
   region's long direction), points as (u, v) on it and their height w along its normal — a
   height field, as a blade region seen by the scanner is.
3. Resampling at ``spacing``: at each node a least-squares quadric w(u, v) of the points within
   1.5 spacings (moments accumulated by bin counts: O(N), 5 M points in about a second), only
   where enough points lie around the node: holes stay NaN, never invented.
4. Statistical outlier removal: points whose residual from the fit exceeds ``outlier_sigma``
   times the robust (MAD) residual scale are removed and the fit is repeated; their count is
   reported.
5. Border rows and columns without full support are trimmed (the planner needs a complete
   border: the reference surface is built from it).
No ROS imports.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from roboturb_msgs_py.layout import MAX_GRID_POINTS


class OrganizeError(ValueError):
    """The cloud cannot be organized; the message says why."""


@dataclass
class OrganizeSettings:
    """How a cloud becomes a grid (SI units)."""

    spacing: float = 0.005
    roi_min: Optional[Sequence[float]] = None     # box in roboturb_base, m (None: see auto)
    roi_max: Optional[Sequence[float]] = None
    auto_roi: bool = False                        # around the deepest deviation
    auto_threshold: float = 0.0005                # m below the smooth fit that counts
    auto_margin: float = 0.03                     # m around the deviating region
    outlier_sigma: float = 4.0
    min_points: int = 6                           # points around a node for a quadric
    radius: float = 1.5                           # neighbourhood, in spacings


@dataclass
class Organized:
    """The grid (rows, cols, 3) in roboturb_base (NaN = no support), the plane frame, counts,
    and per-node density (points per node neighbourhood) and fit residual RMS (m).
    """

    grid: np.ndarray
    origin: np.ndarray
    axes: np.ndarray                               # (3, 3) rows: u, v, w directions
    points_in: int
    points_in_roi: int
    outliers_removed: int
    density: np.ndarray
    residual_rms: np.ndarray
    residual_scale: float
    notes: list[str] = field(default_factory=list)


def plane_frame(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and principal axes (rows u, v, w: w the normal) of points (N, 3); w points to
    +z of roboturb_base when it can (the scanner looks down).
    """
    c = P.mean(axis=0)
    sample = P if len(P) <= 200_000 else P[:: len(P) // 200_000]
    _, _, vt = np.linalg.svd(sample - c, full_matrices=False)
    axes = vt.copy()
    if axes[2, 2] < 0:
        axes[2] *= -1
        axes[1] *= -1
    return c, axes


# the quadric's basis (1, u, v, uu, uv, vv): its products are these 15 monomials u^a v^b
_MONOMIALS = [(a, b) for d in range(5) for a in range(d, -1, -1) for b in [d - a]]
_PRODUCT = [[_MONOMIALS.index((pi[0] + pj[0], pi[1] + pj[1])) for pj in
             ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))]
            for pi in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))]


def _moments(cell, du, dv, w, ncells, shape, sign=1.0):
    """Per-cell sums of the quadric's normal equations: A (6, 6, *shape), b (6, *shape)."""
    powu = [np.ones_like(du), du, du * du, du * du * du, (du * du) ** 2]
    powv = [np.ones_like(dv), dv, dv * dv, dv * dv * dv, (dv * dv) ** 2]
    mono = [np.bincount(cell, powu[a] * powv[b], minlength=ncells) for a, b in _MONOMIALS]
    basis = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
    A = np.empty((6, 6, ncells))
    b = np.empty((6, ncells))
    for i in range(6):
        for j in range(6):
            A[i, j] = mono[_PRODUCT[i][j]]
        b[i] = np.bincount(cell, powu[basis[i][0]] * powv[basis[i][1]] * w, minlength=ncells)
    return sign * A.reshape((6, 6) + shape), sign * b.reshape((6,) + shape)


def _solve_nodes(A, b, nu, nv, s: OrganizeSettings):
    """Quadric coefficients (nv, nu, 6) about every supported node (NaN elsewhere) and the
    point count of each node's neighbourhood, from the per-cell moments.
    """
    # neighbourhood sums: the neighbours' moments re-expressed about the centre node (exact)
    r = int(np.ceil(s.radius))
    Atot = np.zeros_like(A)
    btot = np.zeros_like(b)
    for di in range(-r, r + 1):
        for dj in range(-r, r + 1):
            if di * di + dj * dj > s.radius ** 2 + 1e-9:
                continue
            A2, b2 = _shifted(A, b, dj, di)
            Atot += _roll(A2, di, dj)
            btot += _roll(b2, di, dj)
    count = Atot[0, 0]
    # supported: enough points, on every side of the node (the quadric interpolates, never
    # extrapolates: nodes at the edge of the data or of a hole stay NaN)
    occupied = (A[0, 0] > 0.5).astype(float)

    def side(pairs):
        return sum(_roll(occupied, di, dj) for di, dj in pairs) > 0
    near = side([(0, 0), (-1, 0), (1, 0), (0, -1), (0, 1)])     # a point within ~1 spacing
    ok = near & (count >= s.min_points) & side([(-1, -1), (0, -1), (1, -1)]) & \
        side([(-1, 1), (0, 1), (1, 1)]) & side([(-1, -1), (-1, 0), (-1, 1)]) & \
        side([(1, -1), (1, 0), (1, 1)])
    M = np.moveaxis(Atot, (0, 1), (-2, -1))[ok]
    rhs = np.moveaxis(btot, 0, -1)[ok]
    coef = np.full((nv, nu, 6), np.nan)
    coef[ok] = np.linalg.solve(M + 1e-9 * np.eye(6), rhs[..., None])[..., 0]
    return coef, count


def _roll(a, di, dj):
    """A shifted so that out[..., i, j] = a[..., i + di, j + dj] (zeros outside)."""
    out = np.zeros_like(a)
    ni, nj = a.shape[-2:]
    src_i = slice(max(di, 0), ni + min(di, 0))
    dst_i = slice(max(-di, 0), ni + min(-di, 0))
    src_j = slice(max(dj, 0), nj + min(dj, 0))
    dst_j = slice(max(-dj, 0), nj + min(-dj, 0))
    out[..., dst_i, dst_j] = a[..., src_i, src_j]
    return out


def _shifted(A, b, du, dv):
    """Moments of a cell's points re-expressed about a node (du, dv) cells away: u -> u + du.

    With basis (1, u, v, uu, uv, vv), the map u' = u + du, v' = v + dv is linear: T b(u, v).
    """
    T = np.zeros((6, 6))
    T[0, 0] = 1
    T[1, 0], T[1, 1] = du, 1
    T[2, 0], T[2, 2] = dv, 1
    T[3, 0], T[3, 1], T[3, 3] = du * du, 2 * du, 1
    T[4, 0], T[4, 1], T[4, 2], T[4, 4] = du * dv, dv, du, 1
    T[5, 0], T[5, 2], T[5, 5] = dv * dv, 2 * dv, 1
    A2 = np.einsum('ik,kl...,jl->ij...', T, A, T)
    b2 = np.einsum('ik,k...->i...', T, b)
    return A2, b2


def _roi(P: np.ndarray, s: OrganizeSettings, notes: list[str]
         ) -> tuple[np.ndarray, np.ndarray]:
    """(points inside the region, points that support its border nodes: the region grown by
    the fit's neighbourhood).
    """
    if s.roi_min is not None and s.roi_max is not None:
        lo, hi = np.asarray(s.roi_min, float), np.asarray(s.roi_max, float)
        grow = s.radius * s.spacing
        notes.append(f'region of interest: box {lo.tolist()} .. {hi.tolist()} m')
        return (np.all((P >= lo) & (P <= hi), axis=1),
                np.all((P >= lo - grow) & (P <= hi + grow), axis=1))
    if not s.auto_roi:
        everything = np.ones(len(P), dtype=bool)
        return everything, everything
    c, axes = plane_frame(P)
    L = (P - c) @ axes.T
    # a smooth fit of the whole cloud (quadric in u, v): deviations below it are the erosion
    sub = slice(None, None, max(1, len(P) // 200_000))
    u, v, w = L[sub, 0], L[sub, 1], L[sub, 2]
    B = np.column_stack([np.ones_like(u), u, v, u * u, u * v, v * v])
    coef = np.linalg.lstsq(B, w, rcond=None)[0]
    for _ in range(5):     # robust: refit without the crater and the outliers (3 MAD)
        res = w - B @ coef
        med = np.median(res)
        keep = np.abs(res - med) <= 3 * 1.4826 * np.median(np.abs(res - med)) + 1e-12
        coef = np.linalg.lstsq(B[keep], w[keep], rcond=None)[0]
    Bf = np.column_stack([np.ones(len(L)), L[:, 0], L[:, 1], L[:, 0] ** 2, L[:, 0] * L[:, 1],
                          L[:, 1] ** 2])
    # deep cells: most of their points below the fit (scattered outliers never make a cell deep)
    cell_xy = np.floor(L[:, :2] / (2 * s.spacing)).astype(np.int64)
    cell_xy -= cell_xy.min(axis=0)
    ncols = int(cell_xy[:, 0].max()) + 1
    cell = cell_xy[:, 1] * ncols + cell_xy[:, 0]
    below = (L[:, 2] - Bf @ coef) < -s.auto_threshold
    count = np.bincount(cell)
    frac = np.bincount(cell, below) / np.maximum(count, 1)
    deep = ((frac > 0.5) & (count >= 10))[cell]
    if not deep.any():
        notes.append('automatic region of interest: no deviation found, the whole cloud')
        everything = np.ones(len(P), dtype=bool)
        return everything, everything
    lo = L[deep, :2].min(axis=0) - s.auto_margin
    hi = L[deep, :2].max(axis=0) + s.auto_margin
    notes.append(f'automatic region of interest: {hi[0] - lo[0]:.3f} x {hi[1] - lo[1]:.3f} m '
                 'around the deepest deviation')
    grow = s.radius * s.spacing
    return (np.all((L[:, :2] >= lo) & (L[:, :2] <= hi), axis=1),
            np.all((L[:, :2] >= lo - grow) & (L[:, :2] <= hi + grow), axis=1))


def organize(points: np.ndarray, settings: Optional[OrganizeSettings] = None) -> Organized:
    """The ordered grid of a scan (see the module docstring); raises OrganizeError."""
    s = settings or OrganizeSettings()
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) < 16:
        raise OrganizeError(f'a cloud of at least 16 points (N, 3) is needed, got {P.shape}')
    if not np.isfinite(P).all():
        raise OrganizeError(f'point {int(np.argmax(~np.isfinite(P).all(axis=1)))} not finite')
    notes: list[str] = []
    core, support = _roi(P, s, notes)
    if core.sum() < 16:
        raise OrganizeError(f'only {int(core.sum())} points in the region of interest')
    c, axes = plane_frame(P[core])
    L = (P[support] - c) @ axes.T
    Lc = (P[core] - c) @ axes.T
    h = s.spacing
    lo, hi = Lc[:, :2].min(axis=0), Lc[:, :2].max(axis=0)
    # nodes over the region; the support points around it (within the fit's neighbourhood)
    near = np.all((L[:, :2] >= lo - s.radius * h) & (L[:, :2] <= hi + s.radius * h), axis=1)
    L = L[near]
    u, v, w = L[:, 0] - lo[0], L[:, 1] - lo[1], L[:, 2]
    nu, nv = int(np.floor((hi[0] - lo[0]) / h)) + 1, int(np.floor((hi[1] - lo[1]) / h)) + 1
    off = int(np.ceil(s.radius))                  # nodes run from -off to n + off internally
    u, v = u + off * h, v + off * h
    nu, nv = nu + 2 * off, nv + 2 * off
    Q = P[core]
    if nu * nv > MAX_GRID_POINTS:
        raise OrganizeError(f'{nv} x {nu} nodes at spacing {h} m, above the limit of '
                            f'{MAX_GRID_POINTS}')
    # each point's node and its coordinates about it, in spacings (well conditioned)
    iu = np.clip(np.rint(u / h).astype(np.int64), 0, nu - 1)
    iv = np.clip(np.rint(v / h).astype(np.int64), 0, nv - 1)
    du, dv = u / h - iu, v / h - iv
    cell = iv * nu + iu
    shape, ncells = (nv, nu), nv * nu
    A, b = _moments(cell, du, dv, w, ncells, shape)
    keep = np.ones(len(u), dtype=bool)
    removed, scale = 0, float('nan')
    for _ in range(4):
        coef, count = _solve_nodes(A, b, nu, nv, s)
        k = coef.reshape(ncells, 6)[cell]
        res = w - (k[:, 0] + du * (k[:, 1] + k[:, 3] * du + k[:, 4] * dv)
                   + dv * (k[:, 2] + k[:, 5] * dv))
        valid = np.isfinite(res)
        kv = keep & valid
        scale = 1.4826 * float(np.median(np.abs(res[kv]))) if kv.any() else 0.0
        # only points with a fit to compare with can be outliers; the others stay (they support
        # their neighbours' fits)
        far = keep & valid & (np.abs(res) > s.outlier_sigma * max(scale, 1e-9))
        removed += int(far.sum())
        keep &= ~far
        if far.sum() <= 1e-3 * kv.sum():     # converged: a refit would change ~nothing
            break
        dA, db = _moments(cell[far], du[far], dv[far], w[far], ncells, shape, -1.0)
        A, b = A + dA, b + db
    values = coef[..., 0]
    density = count
    rms = _residual_rms(res, keep & valid, iu, iv, shape)
    grid_local = np.stack(np.meshgrid((np.arange(nu) - off) * h + lo[0],
                                      (np.arange(nv) - off) * h + lo[1]), axis=-1)
    local = np.concatenate([grid_local, values[..., None]], axis=-1)
    grid = local @ axes + c
    grid[~np.isfinite(values)] = np.nan
    crop = (slice(off, nv - off), slice(off, nu - off))
    grid, density, rms = grid[crop], density[crop], rms[crop]
    grid, density, rms = _trim(grid, density, rms, notes)
    if min(grid.shape[:2]) < 4:
        raise OrganizeError(f'the supported region is only {grid.shape[0]} x {grid.shape[1]} '
                            f'nodes at spacing {h} m')
    return Organized(grid, c, axes, len(P), len(Q), removed, density, rms, scale, notes)


def _residual_rms(res, keep, iu, iv, shape):
    cell = iv[keep] * shape[1] + iu[keep]
    n = np.bincount(cell, minlength=shape[0] * shape[1])
    ss = np.bincount(cell, res[keep] ** 2, minlength=shape[0] * shape[1])
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.sqrt(ss / n).reshape(shape)


def _trim(grid, density, rms, notes):
    """Drop border rows/columns with missing nodes until the border is complete."""
    ok = np.isfinite(grid).all(axis=2)
    r0, r1, c0, c1 = 0, ok.shape[0], 0, ok.shape[1]
    while r1 - r0 >= 4 and c1 - c0 >= 4:
        sub = ok[r0:r1, c0:c1]
        sides = {'top': (~sub[0]).sum(), 'bottom': (~sub[-1]).sum(),
                 'left': (~sub[:, 0]).sum(), 'right': (~sub[:, -1]).sum()}
        worst = max(sides, key=sides.get)
        if sides[worst] == 0:
            break
        if worst == 'top':
            r0 += 1
        elif worst == 'bottom':
            r1 -= 1
        elif worst == 'left':
            c0 += 1
        else:
            c1 -= 1
    cut = (r0, ok.shape[0] - r1, c0, ok.shape[1] - c1)
    if any(cut):
        notes.append(f'trimmed unsupported border: rows {cut[0]} + {cut[1]}, columns '
                     f'{cut[2]} + {cut[3]}')
    return grid[r0:r1, c0:c1], density[r0:r1, c0:c1], rms[r0:r1, c0:c1]


def holes(grid: np.ndarray) -> int:
    """Interior nodes without support (NaN)."""
    return int((~np.isfinite(grid).all(axis=2)).sum())



def load_scan(path, settings: Optional[OrganizeSettings] = None) -> tuple[np.ndarray, str]:
    """A grid from any supported file: .npy (rows, cols, 3) or CSV row,col,x,y,z as it is; a
    cloud (PLY, PCD, XYZ, CSV x,y,z) organized with ``settings``. (grid, what was done).
    """
    from pathlib import Path

    from roboturb_msgs_py.cell_scale import scale_refusal

    from .blade import load_grid
    from .scan_files import read_cloud
    path = Path(path)
    if path.suffix == '.npy' or (path.suffix == '.csv' and _is_grid_csv(path)):
        return load_grid(path), f'grid file {path}'
    points = read_cloud(path)
    refusal = scale_refusal(points, 'scan')
    if refusal:
        raise ValueError(f'{path}: {refusal}')
    o = organize(points, settings)
    return o.grid, (f'cloud {path}: {o.points_in} points, {o.outliers_removed} outliers '
                    f'removed, {holes(o.grid)} nodes without support; ' + '; '.join(o.notes))


def _is_grid_csv(path) -> bool:
    with open(path, 'rb') as f:
        head = f.readline(256).decode('utf-8', 'replace').strip().replace(' ', '')
    return head == 'row,col,x,y,z'


def write_figures(o: Organized, folder) -> list:
    """Density and residual maps of an organized scan as PNG files in ``folder``."""
    from pathlib import Path

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from roboturb_msgs_py.figure_files import write_figure_png
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, data, label in (('scan_density.png', o.density,
                               'points per node neighbourhood (count)'),
                              ('scan_residuals.png', o.residual_rms * 1e3,
                               'fit residual RMS per node (mm)')):
        fig, ax = plt.subplots(figsize=(8, 4))
        im = ax.imshow(data, origin='lower', aspect='auto')
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel('column (grid index)')
        ax.set_ylabel('row (grid index)')
        ax.set_title(f'{label}: {o.points_in} points, {o.outliers_removed} outliers removed')
        out.append(write_figure_png(fig, folder / name, dpi=100))
    return out


def main(argv=None) -> int:
    """``ros2 run roboturb_sim organize_scan IN OUT.npy [--spacing S] [--figures DIR]``."""
    import argparse
    import sys

    from roboturb_msgs_py.files import atomic_path

    from .scan_files import ScanFileError, read_cloud
    ap = argparse.ArgumentParser(description='organize a scan file into the planner grid')
    ap.add_argument('cloud', help='PLY, PCD, XYZ or CSV x,y,z file')
    ap.add_argument('out', help='grid file to write (.npy, (rows, cols, 3))')
    ap.add_argument('--spacing', type=float, default=0.005)
    ap.add_argument('--auto-roi', action='store_true', help='around the deepest deviation')
    ap.add_argument('--figures', default=None, help='folder for density/residual PNGs')
    a = ap.parse_args(argv)
    try:
        o = organize(read_cloud(a.cloud), OrganizeSettings(spacing=a.spacing,
                                                           auto_roi=a.auto_roi))
    except (ScanFileError, OrganizeError) as e:
        print(f'organize_scan: {e}', file=sys.stderr)
        return 1
    with atomic_path(a.out) as tmp:
        with open(tmp, 'wb') as f:
            np.save(f, o.grid)
    print(f'{o.grid.shape[0]} x {o.grid.shape[1]} grid, {o.outliers_removed} outliers removed, '
          f'{holes(o.grid)} nodes without support; ' + '; '.join(o.notes))
    if a.figures:
        write_figures(o, a.figures)
    return 0
