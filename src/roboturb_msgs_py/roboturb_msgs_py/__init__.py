"""The Roboturb message contract (ARCHITECTURE.md) in code.

Names, QoS profiles and vectorized numpy <-> message converters; importable with or without a
running ROS graph. Every malformed input raises :class:`ContractError`. The ROS-free part
(:mod:`.names`, :mod:`.layout`, :mod:`.params`, :mod:`.files`, :mod:`.errors`) imports no
message types; the converters below are imported lazily, on first use.
"""

from importlib import import_module
from typing import Any

from .errors import ContractError
from .names import JOINT_NAMES

# imported on first use: an executable loads this package before anything else (entry.py)
_LAZY = {
    'PLAN_DTYPE': '.layout', 'empty_plan': '.layout',
    'cloud_to_grid': '.grid', 'grid_to_cloud': '.grid',
    'cloud_to_plan': '.plan', 'plan_to_cloud': '.plan',
    'create_cloud': '.pointcloud', 'read_points': '.pointcloud',
    'JointTrajectoryArrays': '.trajectory', 'arrays_to_trajectory': '.trajectory',
    'trajectory_to_arrays': '.trajectory',
}

__all__ = ['ContractError', 'JOINT_NAMES', *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(import_module(module, __name__), name)
    globals()[name] = value
    return value
