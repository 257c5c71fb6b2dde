"""Weld plan (structured numpy array) <-> sensor_msgs/PointCloud2 (`/roboturb/plan`).

One point per trajectory sample, height 1, in execution order, layer by layer. Fields, types and
meanings as ARCHITECTURE.md: torch tip x, y, z; unit torch axis nx, ny, nz (into the surface);
unit welding direction tx, ty, tz; layer (0 = contour); bead; kind (0 weld, 1 return, 2 transit,
3 contour); t, seconds from the start of the point's layer.
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from .errors import ContractError
from .pointcloud import create_cloud, read_points, require_fields

PLAN_FIELDS: tuple[tuple[str, str, int], ...] = (
    ('x', '<f4', PointField.FLOAT32), ('y', '<f4', PointField.FLOAT32),
    ('z', '<f4', PointField.FLOAT32),
    ('nx', '<f4', PointField.FLOAT32), ('ny', '<f4', PointField.FLOAT32),
    ('nz', '<f4', PointField.FLOAT32),
    ('tx', '<f4', PointField.FLOAT32), ('ty', '<f4', PointField.FLOAT32),
    ('tz', '<f4', PointField.FLOAT32),
    ('layer', '<u2', PointField.UINT16), ('bead', '<u2', PointField.UINT16),
    ('kind', 'u1', PointField.UINT8), ('t', '<f8', PointField.FLOAT64),
)
# x..tz at 0..35, layer 36, bead 38, kind 40, t 8-byte aligned at 48.
PLAN_DTYPE = np.dtype({
    'names': [f[0] for f in PLAN_FIELDS], 'formats': [f[1] for f in PLAN_FIELDS],
    'offsets': [0, 4, 8, 12, 16, 20, 24, 28, 32, 36, 38, 40, 48], 'itemsize': 56})
MAX_KIND = 3


def empty_plan(n: int) -> np.ndarray:
    """A zeroed plan array of n points (dtype PLAN_DTYPE)."""
    return np.zeros(n, dtype=PLAN_DTYPE)


def validate_plan(plan: np.ndarray) -> None:
    """Raise ContractError naming the first bad point: non-finite values, unknown kind."""
    if plan.dtype.names is None or set(plan.dtype.names) != set(PLAN_DTYPE.names):
        raise ContractError(f'plan must have the fields {PLAN_DTYPE.names}')
    for name in ('x', 'y', 'z', 'nx', 'ny', 'nz', 'tx', 'ty', 'tz', 't'):
        bad = np.flatnonzero(~np.isfinite(plan[name]))
        if bad.size:
            raise ContractError(f"plan field '{name}' is not finite at point {bad[0]}")
    bad = np.flatnonzero(plan['kind'] > MAX_KIND)
    if bad.size:
        raise ContractError(f"plan field 'kind' = {plan['kind'][bad[0]]} unknown at point {bad[0]}")


def plan_to_cloud(plan: np.ndarray, header: Header) -> PointCloud2:
    """Encode a plan array (any structured array with the plan fields) as a height-1 cloud."""
    plan = np.asarray(plan).reshape(-1)
    validate_plan(plan)
    packed = np.empty(plan.shape, dtype=PLAN_DTYPE)
    for name in PLAN_DTYPE.names:
        packed[name] = plan[name]
    return create_cloud(header, packed, is_dense=True)


def cloud_to_plan(cloud: PointCloud2) -> np.ndarray:
    """Decode a plan cloud into an array of dtype PLAN_DTYPE, shape (n,) (raises ContractError)."""
    require_fields(cloud, [(name, (dt,)) for name, _, dt in PLAN_FIELDS])
    if cloud.height != 1:
        raise ContractError(f'a plan cloud has height 1, got height {cloud.height}')
    points = read_points(cloud).reshape(-1)
    plan = np.empty(points.shape, dtype=PLAN_DTYPE)
    for name in PLAN_DTYPE.names:
        plan[name] = points[name]
    validate_plan(plan)
    return plan
