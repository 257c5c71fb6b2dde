"""The transform tree of the Roboturb as /tf publishes it: one parent -> child transform per URDF
joint, from the same model data the URDF is generated from (roboturb_description.urdf). No ROS
imports.

A joint's transform is its origin at q = 0 (T_parent_joint), then its motion: a rotation by q
about its unit axis (revolute) or a translation by q along it (prismatic), as a URDF reader
composes them; the fixed tool frame is static (/tf_static).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .model import PRISMATIC, REVOLUTE, Model
from .transforms import joint_motion


def link_transforms(model: Model, q: np.ndarray) -> list[tuple[str, str, np.ndarray]]:
    """(parent link, child link, T_parent_child (4, 4)) of every joint at positions q (n,),
    m or rad in the model's joint order.
    """
    out = []
    for j, value in zip(model.joints, np.asarray(q, dtype=float)):
        if j.kind not in (PRISMATIC, REVOLUTE):
            raise ValueError(f"joint '{j.name}': a URDF tree has no {j.kind} joint")
        out.append((j.parent, j.child, j.origin @ joint_motion(j.axis, j.kind == PRISMATIC,
                                                               value)))
    return out


def static_transforms(model: Model) -> list[tuple[str, str, np.ndarray]]:
    """The fixed frames (the tool): (parent link, child link, T_parent_child)."""
    if model.T_tool is None:
        return []
    return [(model.tool_parent, model.tool_name, np.asarray(model.T_tool, dtype=float))]


def link_poses(model: Model, q: np.ndarray) -> dict[str, np.ndarray]:
    """T_root_link (4, 4) of every link at q: the tree's transforms chained from the root."""
    poses = {model.root: np.eye(4)}
    for parent, child, T in link_transforms(model, q) + static_transforms(model):
        poses[child] = poses[parent] @ T
    return poses


def quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (x, y, z, w) of a rotation matrix (3, 3), or (n, 4) of n rotations
    (n, 3, 3) (geometry_msgs order).
    """
    return Rotation.from_matrix(R).as_quat()
