"""sensor_msgs/JointState helpers (`/joint_states`)."""

from __future__ import annotations

import array
from typing import Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from .errors import ContractError


def make_joint_state(names: Sequence[str], stamp: Time, position: np.ndarray,
                     velocity: Optional[np.ndarray] = None,
                     effort: Optional[np.ndarray] = None) -> JointState:
    """A JointState with position (m or rad), velocity, effort (N or N·m) of each named joint."""
    msg = JointState(header=Header(stamp=stamp), name=list(names))
    for label, value in (('position', position), ('velocity', velocity), ('effort', effort)):
        if value is None:
            continue
        value = np.ascontiguousarray(value, dtype=float).reshape(-1)
        if value.size != len(names):
            raise ContractError(f'{label} has {value.size} values for {len(names)} joints')
        if not np.isfinite(value).all():
            raise ContractError(f'{label} is not finite for joint '
                                f'{names[int(np.argmax(~np.isfinite(value)))]}')
        # an array.array('d') is taken as it is; a list is checked element by element
        setattr(msg, label, array.array('d', value.tobytes()))
    return msg


def joint_state_arrays(msg: JointState, names: Sequence[str]
                       ) -> tuple[np.ndarray, Optional[np.ndarray], Optional[np.ndarray]]:
    """Position, velocity, effort of ``names`` (in that order) from a JointState.

    Raises ContractError when a joint is missing or a field's length does not match the names.
    """
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        raise ContractError(f'joint_states lacks joints {missing}')
    order = np.array([index[n] for n in names])
    out = []
    for label in ('position', 'velocity', 'effort'):
        values = np.asarray(getattr(msg, label), dtype=float)
        if values.size == 0 and label != 'position':
            out.append(None)
            continue
        if values.size != len(msg.name):
            raise ContractError(f'joint_states {label} has {values.size} values for '
                                f'{len(msg.name)} names')
        out.append(values[order])
    return out[0], out[1], out[2]
