"""Organized measured grid (rows, cols, 3) <-> sensor_msgs/PointCloud2 (`/roboturb/surface/grid`).

height = rows, width = cols, row-major as the thesis's matrices c_x, c_y, c_z (seed 001, §2.1);
fields x, y, z FLOAT32 in metres; a missing point is NaN in all three fields, and then
``is_dense`` is false.
"""

from __future__ import annotations

import array
import os

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from .errors import ContractError
from .finite_kernel import copy_missing_nan, count_missing, set_missing_nan
from .layout import MAX_GRID_POINTS
from .pointcloud import cloud_with_data, is_packed_xyz32, read_points, require_fields
from .pools import LazyPool

GRID_DTYPE = np.dtype({'names': ['x', 'y', 'z'], 'formats': ['<f4'] * 3,
                       'offsets': [0, 4, 8], 'itemsize': 12})
_FLOAT_TYPES = (PointField.FLOAT32, PointField.FLOAT64)
_READ_AS_IS = (np.dtype('<f4'), np.dtype('<f8'))     # the encoder's kernel reads these
_SPLIT_POINTS = 250_000       # grids this large are copied and checked in two halves at once
_POOL = LazyPool(1, 'grid-check')


def grid_to_cloud(grid: np.ndarray, header: Header) -> PointCloud2:
    """Encode a grid of shape (rows, cols, 3), metres, NaN for missing points.

    A point with any non-finite coordinate (as float32) is sent as NaN in all three fields.
    One compiled pass copies the points into the message's buffer and finds the missing ones
    (a large grid's halves on two threads); a float32 or float64 grid in C order is read as it
    is, any other is converted first.
    """
    grid = np.asarray(grid)
    if grid.ndim != 3 or grid.shape[2] != 3:
        raise ContractError(f'grid must have shape (rows, cols, 3), got {grid.shape}')
    if grid.dtype not in _READ_AS_IS:
        grid = grid.astype('<f4')
    src = np.ascontiguousarray(grid).reshape(-1)
    # the message's buffer, filled by the kernel (array.array has no uninitialized
    # constructor: repeating one zero byte is its cheapest, a plain memset)
    data = array.array('B', b'\0') * (4 * src.size)
    missing = _split(copy_missing_nan, src, np.frombuffer(data, dtype='<f4'))
    return cloud_with_data(header, grid.shape[0], grid.shape[1], GRID_DTYPE, data,
                           is_dense=missing == 0)



def _split(kernel, flat: np.ndarray, *out: np.ndarray):
    """``kernel(flat, *out)`` (a nogil kernel over points x, y, z one after another), a large
    array's second half on another thread meanwhile (one pass is bound by memory, not
    arithmetic); the halves' results added.
    """
    n = flat.size // 3
    if n < _SPLIT_POINTS or (os.cpu_count() or 1) < 2:
        return kernel(flat, *out)
    half = 3 * (n // 2)
    other = _POOL.get().submit(kernel, flat[half:], *(o[half:] for o in out))
    first = kernel(flat[:half], *(o[:half] for o in out))
    second = other.result()
    if isinstance(first, tuple):
        return tuple(a + b for a, b in zip(first, second))
    return first + second


def _missing(xyz: np.ndarray) -> tuple[bool, bool]:
    """(whether some point of ``xyz`` (rows, cols, 3), C-contiguous, has a non-finite
    coordinate; whether some of those are not NaN in all three coordinates yet).
    """
    missing, to_fix = _split(count_missing, xyz.reshape(-1))
    return missing > 0, to_fix > 0


def _with_missing_nan(xyz: np.ndarray, in_place: bool) -> np.ndarray:
    """``xyz`` (rows, cols, 3) with its missing points NaN in all three: fixed in place where
    it is this module's own copy, else a fixed copy (the caller's grid or the message's buffer
    stays as it is).
    """
    fixed = xyz if in_place else xyz.copy()
    set_missing_nan(fixed.reshape(-1))
    return fixed


def cloud_to_grid(cloud: PointCloud2, dtype: type = np.float32, copy: bool = False
                  ) -> np.ndarray:
    """Decode an organized cloud into a grid of shape (rows, cols, 3) (raises ContractError).

    A point with a NaN (or any non-finite) coordinate comes back NaN in all three coordinates.
    For the contract's layout (packed little-endian x, y, z float32) and ``dtype`` float32 the
    grid is a view of the message's buffer (no copy) unless ``copy`` or a missing point needs
    fixing; any other layout is converted (a copy). ``dtype``: float32 or float64.
    """
    if np.dtype(dtype) not in (np.float32, np.float64):
        raise ContractError(f'grid dtype must be float32 or float64, got {np.dtype(dtype)}')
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
    if _missing(grid)[1]:
        grid = _with_missing_nan(grid, in_place=grid.flags.owndata)
    return grid
