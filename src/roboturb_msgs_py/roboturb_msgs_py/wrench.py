"""geometry_msgs/WrenchStamped helpers (`/roboturb/wrench`, frame torch_tip)."""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
from std_msgs.msg import Header

from .errors import ContractError
from .names import FRAME_TOOL


def make_wrench(stamp: Time, force: np.ndarray, torque: np.ndarray,
                frame_id: str = FRAME_TOOL) -> WrenchStamped:
    """The force (N) and torque (N m) the environment exerts on the tool, in ``frame_id``."""
    f, m = (np.asarray(v, dtype=float).reshape(-1) for v in (force, torque))
    if f.size != 3 or m.size != 3:
        raise ContractError(f'force and torque need 3 values each, got {f.size} and {m.size}')
    if not (np.isfinite(f).all() and np.isfinite(m).all()):
        raise ContractError('wrench is not finite')
    return WrenchStamped(header=Header(stamp=stamp, frame_id=frame_id),
                         wrench=Wrench(force=Vector3(x=f[0], y=f[1], z=f[2]),
                                       torque=Vector3(x=m[0], y=m[1], z=m[2])))


def wrench_arrays(msg: WrenchStamped) -> tuple[np.ndarray, np.ndarray]:
    """(force (3,), torque (3,)) of a WrenchStamped."""
    w = msg.wrench
    return (np.array([w.force.x, w.force.y, w.force.z]),
            np.array([w.torque.x, w.torque.y, w.torque.z]))
