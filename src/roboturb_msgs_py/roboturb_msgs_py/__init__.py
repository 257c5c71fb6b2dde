"""The Roboturb message contract (ARCHITECTURE.md) in code.

Names, QoS profiles and vectorized numpy <-> message converters; importable with or without a
running ROS graph. Every malformed input raises :class:`ContractError`.
"""

from .errors import ContractError
from .grid import cloud_to_grid, grid_to_cloud
from .names import JOINT_NAMES
from .plan import PLAN_DTYPE, cloud_to_plan, empty_plan, plan_to_cloud
from .pointcloud import create_cloud, read_points
from .trajectory import JointTrajectoryArrays, arrays_to_trajectory, trajectory_to_arrays

__all__ = [
    'ContractError', 'JOINT_NAMES', 'PLAN_DTYPE', 'JointTrajectoryArrays',
    'arrays_to_trajectory', 'cloud_to_grid', 'cloud_to_plan', 'create_cloud', 'empty_plan',
    'grid_to_cloud', 'plan_to_cloud', 'read_points', 'trajectory_to_arrays',
]
