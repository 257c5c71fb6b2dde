"""Joint trajectory arrays <-> trajectory_msgs/JointTrajectory (`/roboturb/joint_trajectory`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Duration
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .errors import ContractError
from .layout import MAX_TRAJECTORY_POINTS

MAX_SECONDS = 2.0 ** 31 - 1.0   # builtin_interfaces/Duration.sec is int32


@dataclass
class JointTrajectoryArrays:
    """A joint trajectory as arrays.

    names: joint names, length J. t: (N,) time from start, s. positions, velocities,
    accelerations: (N, J) in m or rad (per joint), their rates; velocities and accelerations may
    be None when the trajectory does not carry them.
    """

    names: tuple[str, ...]
    t: np.ndarray
    positions: np.ndarray
    velocities: Optional[np.ndarray] = None
    accelerations: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        self.names = tuple(self.names)
        self.t = np.asarray(self.t, dtype=float).reshape(-1)
        n, j = self.t.size, len(self.names)
        for label in ('positions', 'velocities', 'accelerations'):
            value = getattr(self, label)
            if value is None:
                continue
            value = np.asarray(value, dtype=float)
            if value.shape != (n, j):
                raise ContractError(f'{label} must have shape ({n}, {j}), got {value.shape}')
            bad = np.argwhere(~np.isfinite(value))
            if bad.size:
                raise ContractError(f'{label} not finite at point {bad[0][0]}, '
                                    f'joint {self.names[bad[0][1]]}')
            setattr(self, label, value)
        bad = np.flatnonzero(~np.isfinite(self.t))
        if bad.size:
            raise ContractError(f'time_from_start not finite at point {bad[0]}')


def seconds_to_duration(t: float) -> Duration:
    """Duration from seconds (t >= 0), nanoseconds rounded, carried into seconds."""
    sec = int(np.floor(t))
    nsec = int(round((t - sec) * 1e9))
    if nsec >= 1_000_000_000:
        sec, nsec = sec + 1, nsec - 1_000_000_000
    return Duration(sec=sec, nanosec=nsec)


def duration_to_seconds(d: Duration) -> float:
    """Seconds of a builtin_interfaces Duration or Time."""
    return d.sec + d.nanosec * 1e-9


def arrays_to_trajectory(traj: JointTrajectoryArrays, header: Header) -> JointTrajectory:
    """Encode arrays as a JointTrajectory; every point carries what the arrays carry."""
    if np.any(traj.t < 0):
        raise ContractError(f'time_from_start negative at point {int(np.argmax(traj.t < 0))}')
    if np.any(traj.t >= MAX_SECONDS):
        k = int(np.argmax(traj.t >= MAX_SECONDS))
        raise ContractError(f'time_from_start {traj.t[k]:.6g} s at point {k} does not fit a '
                            f'Duration (int32 seconds)')
    pos = traj.positions.tolist()
    vel = traj.velocities.tolist() if traj.velocities is not None else None
    acc = traj.accelerations.tolist() if traj.accelerations is not None else None
    points = []
    for i, t in enumerate(traj.t.tolist()):
        p = JointTrajectoryPoint(positions=pos[i], time_from_start=seconds_to_duration(t))
        if vel is not None:
            p.velocities = vel[i]
        if acc is not None:
            p.accelerations = acc[i]
        points.append(p)
    return JointTrajectory(header=header, joint_names=list(traj.names), points=points)


def trajectory_to_arrays(msg: JointTrajectory,
                         expected_names: Optional[Sequence[str]] = None,
                         require_increasing: bool = True) -> JointTrajectoryArrays:
    """Decode and validate a JointTrajectory (raises ContractError naming point and field).

    With ``expected_names`` the joints must be exactly those (any order); the arrays come back in
    the expected order. Velocities/accelerations are returned only when every point has them.
    """
    names = list(msg.joint_names)
    if not names:
        raise ContractError('joint_names is empty')
    if len(set(names)) != len(names):
        raise ContractError(f'joint_names has duplicates: {names}')
    order = np.arange(len(names))
    if expected_names is not None:
        unknown = [n for n in names if n not in expected_names]
        missing = [n for n in expected_names if n not in names]
        if unknown or missing:
            raise ContractError(f'joint names do not match: unknown {unknown}, missing {missing}')
        order = np.array([names.index(n) for n in expected_names])
        names = list(expected_names)
    if not msg.points:
        raise ContractError('trajectory has no points')
    if len(msg.points) > MAX_TRAJECTORY_POINTS:
        raise ContractError(f'trajectory of {len(msg.points)} points is above the limit of '
                            f'{MAX_TRAJECTORY_POINTS} points')
    j = len(names)
    n = len(msg.points)
    t = np.empty(n)
    pos = np.empty((n, j))
    have = {'velocities': True, 'accelerations': True}
    vel = np.empty((n, j))
    acc = np.empty((n, j))
    for i, p in enumerate(msg.points):
        t[i] = duration_to_seconds(p.time_from_start)
        if len(p.positions) != j:
            raise ContractError(f'point {i}: {len(p.positions)} positions for {j} joints')
        pos[i] = p.positions
        for label, out in (('velocities', vel), ('accelerations', acc)):
            values = getattr(p, label)
            if len(values) == 0:
                have[label] = False
            elif len(values) != j:
                raise ContractError(f'point {i}: {len(values)} {label} for {j} joints')
            elif have[label]:
                out[i] = values
    if require_increasing:
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0]) + 1
            raise ContractError(f'time_from_start not strictly increasing at point {k} '
                                f'({t[k]:.9f} s after {t[k - 1]:.9f} s)')
    return JointTrajectoryArrays(
        names=tuple(names), t=t, positions=pos[:, order],
        velocities=vel[:, order] if have['velocities'] else None,
        accelerations=acc[:, order] if have['accelerations'] else None)
