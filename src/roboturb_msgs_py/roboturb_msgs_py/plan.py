"""Weld plan (structured numpy array) <-> sensor_msgs/PointCloud2 (`/roboturb/plan`).

One point per trajectory sample, height 1, in execution order, layer by layer. Fields, types and
meanings as ARCHITECTURE.md, layout in :mod:`roboturb_msgs_py.layout`: torch tip x, y, z; unit
torch axis nx, ny, nz (into the surface); unit welding direction tx, ty, tz; layer (0 = contour);
bead; kind (0 weld, 1 return, 2 transit, 3 contour); t, seconds from the start of its layer.
"""

from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from .errors import ContractError
from .layout import PLAN_DTYPE, validate_plan
from .layout import PLAN_FIELDS as LAYOUT_FIELDS
from .pointcloud import create_cloud, read_points, require_fields, require_frame

_POINTFIELD_TYPES = {'<f4': PointField.FLOAT32, '<u2': PointField.UINT16,
                     'u1': PointField.UINT8, '<f8': PointField.FLOAT64}
# (name, numpy format, PointField datatype) of every plan field.
PLAN_FIELDS = tuple((name, fmt, _POINTFIELD_TYPES[fmt]) for name, fmt, _ in LAYOUT_FIELDS)


def plan_to_cloud(plan: np.ndarray, header: Header) -> PointCloud2:
    """Encode a plan array (any structured array with the plan fields) as a height-1 cloud."""
    plan = np.asarray(plan).reshape(-1)
    validate_plan(plan)
    packed = np.empty(plan.shape, dtype=PLAN_DTYPE)
    for name in PLAN_DTYPE.names:
        packed[name] = plan[name]
    return create_cloud(header, packed, is_dense=True)


def cloud_to_plan(cloud: PointCloud2) -> np.ndarray:
    """Decode a plan cloud into an array of dtype PLAN_DTYPE, shape (n,) (raises ContractError);
    the plan must be in ``roboturb_base`` (a plan in another frame is refused with its name).
    """
    require_frame(cloud, 'plan')
    require_fields(cloud, [(name, (dt,)) for name, _, dt in PLAN_FIELDS])
    if cloud.height != 1:
        raise ContractError(f'a plan cloud has height 1, got height {cloud.height}')
    points = read_points(cloud).reshape(-1)
    plan = np.empty(points.shape, dtype=PLAN_DTYPE)
    for name in PLAN_DTYPE.names:
        plan[name] = points[name]
    validate_plan(plan)
    return plan
