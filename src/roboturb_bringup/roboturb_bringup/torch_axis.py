"""The torch's roll about its own axis: what the IK's ``torch_axis_free`` (the 5-D task) used,
and what the 6-D task (the thesis's: the tool's x axis on the plan's welding direction) would
have asked of joint 7 and of the clearances, for the report.

The torch lies on joint 7's axis (roboturb_description, ``tool``), so with the tip and the axis
fixed the roll is joint 7's alone: the 6-D posture of a solved point is the same joints 1-6
and joint 7 turned back by the roll (checked against a 6-D solve in the tests).
"""

from __future__ import annotations

import numpy as np

from roboturb_description.model import Model
from roboturb_description.scene import Scene
from roboturb_description.transforms import pose_from_axes
from roboturb_description.volumes import arm_volumes

from .link_clearance import coal_link_clearances


def torch_roll(tool_poses: np.ndarray, plan_rows: np.ndarray) -> np.ndarray:
    """Roll (N,) rad about the torch axis from the plan's welding direction to the tool's x
    axis, for tool poses (N, 4, 4) at the plan's points (structured rows with n*, t*).
    """
    z = np.stack([plan_rows[k] for k in ('nx', 'ny', 'nz')], axis=1).astype(float)
    x = np.stack([plan_rows[k] for k in ('tx', 'ty', 'tz')], axis=1).astype(float)
    planned = pose_from_axes(np.zeros_like(z), z, x)[:, :3, 0]
    x_tool, z_tool = tool_poses[:, :3, 0], tool_poses[:, :3, 2]
    return np.arctan2(np.einsum('ij,ij->i', np.cross(planned, x_tool), z_tool),
                      np.einsum('ij,ij->i', planned, x_tool))


def six_d_postures(Q: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """The 6-D task's postures (N, 7) for the solved postures Q (N, 7) with torch roll ``roll``
    (N,): joint 7 turned back by the roll (the tool's z is joint 7's axis reversed, so a turn
    +a of joint 7 rolls the tool by -a).
    """
    out = np.array(Q, dtype=float)
    out[:, 6] += roll
    return out


def torch_axis_summary(model: Model, scene: Scene, tool_poses: dict, plan_rows: dict,
                       postures: dict, axis_free: bool) -> dict:
    """The report's section: per path (name -> tool poses (N, 4, 4), plan rows, postures
    (N, 7)) the roll used (rad), joint 7's travel (rad, the sum of its steps' sizes) with the
    roll free and with the 6-D task, and the smallest clearance by coal of the link volumes
    the scene names (all when it names none) for both (m).
    """
    caps = [c for c in arm_volumes(model) if not scene.links or c.name in scene.links]
    out: dict = {'torch_axis_free': bool(axis_free)}
    for path, poses in tool_poses.items():
        roll = torch_roll(poses, plan_rows[path])
        Q = postures[path]
        Q6 = six_d_postures(Q, roll)
        clear = coal_link_clearances(model, caps, scene, Q).min(initial=np.inf)
        clear6 = coal_link_clearances(model, caps, scene, Q6).min(initial=np.inf)
        out[path] = {'roll_rad': [float(roll.min()), float(roll.max())],
                     'joint_7_travel_rad': float(np.abs(np.diff(Q[:, 6])).sum()),
                     'joint_7_travel_6d_rad': float(np.abs(np.diff(Q6[:, 6])).sum()),
                     'min_link_clearance_m': float(clear),
                     'min_link_clearance_6d_m': float(clear6),
                     'clearance_gain_m': float(clear - clear6)}
    out['note'] = ('the torch lies on joint 7\'s axis: freeing the roll leaves joints 1-6 and '
                   'every link volume where the 6-D task puts them (gain 0 up to rounding); it '
                   'spares joint 7 the roll that keeps the tool\'s x on the welding direction')
    return out
