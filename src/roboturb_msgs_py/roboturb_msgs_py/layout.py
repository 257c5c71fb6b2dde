"""The weld plan's layout and point kinds, without message types (ARCHITECTURE.md).

The planner builds plans and the IK reads them with these definitions; the PointCloud2 encoding
in :mod:`roboturb_msgs_py.plan` uses the same fields, types and offsets. No ROS imports.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from .errors import ContractError

# Plan point kinds (field `kind` of /roboturb/plan).
KIND_WELD: Final = 0
KIND_RETURN: Final = 1
KIND_TRANSIT: Final = 2
KIND_CONTOUR: Final = 3
KIND_NAMES: Final = {KIND_WELD: 'weld', KIND_RETURN: 'return', KIND_TRANSIT: 'transit',
                     KIND_CONTOUR: 'contour'}
MAX_KIND: Final = KIND_CONTOUR

# Layer 0 of a plan is the contour of the eroded region.
LAYER_CONTOUR: Final = 0

# (name, numpy format, byte offset): x..tz at 0..35, layer 36, bead 38, kind 40, t at 48
# (8-byte aligned), 56 bytes a point.
PLAN_FIELDS: Final = (
    ('x', '<f4', 0), ('y', '<f4', 4), ('z', '<f4', 8),
    ('nx', '<f4', 12), ('ny', '<f4', 16), ('nz', '<f4', 20),
    ('tx', '<f4', 24), ('ty', '<f4', 28), ('tz', '<f4', 32),
    ('layer', '<u2', 36), ('bead', '<u2', 38), ('kind', 'u1', 40), ('t', '<f8', 48),
)
PLAN_DTYPE: Final = np.dtype({
    'names': [f[0] for f in PLAN_FIELDS], 'formats': [f[1] for f in PLAN_FIELDS],
    'offsets': [f[2] for f in PLAN_FIELDS], 'itemsize': 56})
FLOAT_FIELDS: Final = ('x', 'y', 'z', 'nx', 'ny', 'nz', 'tx', 'ty', 'tz', 't')


def empty_plan(n: int) -> np.ndarray:
    """A zeroed plan array of n points (dtype PLAN_DTYPE)."""
    return np.zeros(n, dtype=PLAN_DTYPE)


def validate_plan(plan: np.ndarray) -> None:
    """Raise ContractError naming the first bad point.

    Checks: the fields, finite values, known kinds, and per layer a time ``t`` that is >= 0 and
    strictly increasing (the contract's rules for /roboturb/plan).
    """
    if plan.dtype.names is None or set(plan.dtype.names) != set(PLAN_DTYPE.names):
        raise ContractError(f'plan must have the fields {PLAN_DTYPE.names}')
    for name in FLOAT_FIELDS:
        bad = np.flatnonzero(~np.isfinite(plan[name]))
        if bad.size:
            raise ContractError(f"plan field '{name}' is not finite at point {bad[0]}")
    bad = np.flatnonzero(plan['kind'] > MAX_KIND)
    if bad.size:
        raise ContractError(f"plan field 'kind' = {plan['kind'][bad[0]]} unknown at point "
                            f"{bad[0]}")
    t = plan['t']
    bad = np.flatnonzero(t < 0)
    if bad.size:
        raise ContractError(f"plan field 't' = {t[bad[0]]} is negative at point {bad[0]}")
    same_layer = plan['layer'][1:] == plan['layer'][:-1]
    bad = np.flatnonzero(same_layer & (np.diff(t) <= 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise ContractError(f"plan field 't' not strictly increasing at point {k} "
                            f"(layer {plan['layer'][k]}: {t[k - 1]} then {t[k]})")

# Size limits checked where input enters, before any allocation (ARCHITECTURE.md; a grid or
# trajectory above them is refused with its size).
MAX_GRID_POINTS: Final = 1_000_000
MAX_TRAJECTORY_POINTS: Final = 200_000
MAX_CLOUD_POINTS: Final = 20_000_000
