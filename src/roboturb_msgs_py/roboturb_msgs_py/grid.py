"""Organized measured grid (rows, cols, 3) <-> sensor_msgs/PointCloud2 (`/roboturb/surface/grid`).

height = rows, width = cols, row-major as the thesis's matrices c_x, c_y, c_z (seed 001, §2.1);
fields x, y, z FLOAT32 in metres; a missing point is NaN in all three fields, and then
``is_dense`` is false.
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from .errors import ContractError
from .layout import MAX_GRID_POINTS
from .pointcloud import create_cloud, is_packed_xyz32, read_points, require_fields

GRID_DTYPE = np.dtype({'names': ['x', 'y', 'z'], 'formats': ['<f4'] * 3,
                       'offsets': [0, 4, 8], 'itemsize': 12})
_FLOAT_TYPES = (PointField.FLOAT32, PointField.FLOAT64)


def grid_to_cloud(grid: np.ndarray, header: Header) -> PointCloud2:
    """Encode a grid of shape (rows, cols, 3), metres, NaN for missing points.

    A point with any non-finite coordinate is sent as NaN in all three fields. One copy (into
    the message's buffer); a float32 grid whose missing points are already all-NaN is not copied
    before that.
    """
    grid = np.asarray(grid)
    if grid.ndim != 3 or grid.shape[2] != 3:
        raise ContractError(f'grid must have shape (rows, cols, 3), got {grid.shape}')
    xyz = np.ascontiguousarray(grid, dtype='<f4')
    missing, fix = _missing(xyz)
    if fix:
        xyz = xyz.copy() if np.shares_memory(xyz, grid) else xyz
        xyz.reshape(-1, 3)[missing] = np.nan
    # (rows, cols, 3) little-endian float32 is byte for byte the GRID_DTYPE layout.
    points = xyz.view(GRID_DTYPE).reshape(grid.shape[:2])
    return create_cloud(header, points, is_dense=missing is None)


def _missing(xyz: np.ndarray) -> tuple[np.ndarray | None, bool]:
    """(flat indices of the points (rows x cols) with a non-finite coordinate, or None if all
    are finite; whether some of them are not NaN in all three coordinates yet).
    """
    # NaN and inf propagate through sums, so a finite sum means finite terms; a huge finite
    # value may overflow one, so the points flagged are checked coordinate by coordinate
    with np.errstate(over='ignore', invalid='ignore'):
        if np.isfinite(xyz.sum()):
            return None, False
        flagged = np.flatnonzero(~np.isfinite(xyz[..., 0] + xyz[..., 1] + xyz[..., 2]))
    points = xyz.reshape(-1, 3)[flagged]
    bad = ~np.isfinite(points).all(axis=1)
    if not bad.any():
        return None, False
    return flagged[bad], not bool(np.isnan(points[bad]).all())


def cloud_to_grid(cloud: PointCloud2, dtype: type = np.float32, copy: bool = False
                  ) -> np.ndarray:
    """Decode an organized cloud into a grid of shape (rows, cols, 3) (raises ContractError).

    A point with a NaN (or any non-finite) coordinate comes back NaN in all three coordinates.
    For the contract's layout (packed little-endian x, y, z float32) and ``dtype`` float32 the
    grid is a view of the message's buffer (no copy) unless ``copy`` or a missing point needs
    fixing; any other layout or dtype is converted (a copy).
    """
    require_fields(cloud, [(n, _FLOAT_TYPES) for n in 'xyz'])
    if cloud.height < 2 or cloud.width < 2:
        raise ContractError(
            f'unorganized cloud (height {cloud.height}, width {cloud.width}): a grid needs '
            'height = rows >= 2 and width = cols >= 2')
    if cloud.height * cloud.width > MAX_GRID_POINTS:
        raise ContractError(f'grid of {cloud.height} x {cloud.width} = '
                            f'{cloud.height * cloud.width} points is above the limit of '
                            f'{MAX_GRID_POINTS} points')
    if is_packed_xyz32(cloud):
        grid = np.frombuffer(cloud.data, dtype='<f4').reshape(cloud.height, cloud.width, 3)
        if np.dtype(dtype) != np.float32 or copy:
            grid = grid.astype(dtype)
    else:
        points = read_points(cloud)
        grid = np.stack([points['x'], points['y'], points['z']], axis=-1).astype(dtype)
    missing, fix = _missing(grid)
    if fix:
        if not grid.flags.owndata:
            grid = grid.copy()
        grid.reshape(-1, 3)[missing] = np.nan
    return grid
