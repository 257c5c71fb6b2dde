"""Joint trajectory arrays <-> trajectory_msgs/JointTrajectory (`/roboturb/joint_trajectory`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Duration
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .cdr import CDRReader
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


def trajectory_from_serialized(raw: bytes, expected_names: Optional[Sequence[str]] = None
                               ) -> tuple[tuple[int, int], JointTrajectoryArrays]:
    """Decode a serialized JointTrajectory (a raw subscription's bytes) without building the
    message objects: ((stamp sec, nanosec), arrays), with the checks of
    :func:`trajectory_to_arrays`. Plain Python between array reads, so a large trajectory does
    not hold the interpreter lock for long (other threads keep running).
    """
    r = CDRReader(raw, 'serialized trajectory')
    stamp = (r.i32(), r.u32())
    r.string()                                   # frame_id
    names = [r.string() for _ in range(r.u32())]
    if not names:
        want = f': expected {", ".join(expected_names)}' if expected_names else ''
        raise ContractError(f'joint_names is empty{want}')
    n = r.u32()
    if n > MAX_TRAJECTORY_POINTS:
        raise ContractError(f'trajectory of {n} points is above the limit of '
                            f'{MAX_TRAJECTORY_POINTS} points')
    points = _Points(n, len(names))
    layouts = [_read_point(r, points, i) for i in range(min(n, 2))]
    if n > 2 and not _read_uniform(r, points, layouts[1], n):
        for i in range(2, n):
            _read_point(r, points, i)
    return stamp, _arrays(names, points, expected_names, True)


def _read_point(r: CDRReader, points: '_Points', i: int) -> dict:
    """Read point i; its layout: start, (count offset, count) and value offsets, time offset."""
    start = r.pos
    layout = {'start': start, 'counts': [], 'values': []}
    for label in (*_LABELS, 'effort'):
        v, count_at, at = r.doubles()
        layout['counts'].append((count_at - start, len(v)))
        if label != 'effort':
            points.put(label, i, v)
            layout['values'].append((label, at - start, len(v)))
    sec = r.i32()
    layout['time'] = r.pos - 4 - start
    points.t[i] = sec + r.u32() * 1e-9
    layout['stride'] = r.pos - start
    return layout


def _read_uniform(r: CDRReader, points: '_Points', layout: dict, n: int) -> bool:
    """Read points 2.. at once when they repeat point 1's layout (the usual case: the same
    counts everywhere and, from point 1 on, the same alignment: a constant stride). True when
    done; False, with nothing consumed, when the bytes do not fit that layout.
    """
    stride, start = layout['stride'], r.pos
    # (serialized buffers may carry padding after the message: only a shortfall disqualifies)
    if (start - layout['start']) % 8 or len(r.buf) - start < (n - 2) * stride:
        return False
    rows = np.frombuffer(r.buf, dtype=np.uint8, count=(n - 2) * stride,
                         offset=start).reshape(n - 2, stride)

    def column(off: int, width: int, dtype: str) -> np.ndarray:
        return np.ascontiguousarray(rows[:, off:off + width]).view(dtype)

    if any(np.any(column(off, 4, '<u4')[:, 0] != count) for off, count in layout['counts']):
        return False
    for label, off, count in layout['values']:
        if count:
            points.values[label][2:] = column(off, 8 * count, '<f8')
        points.lengths[label][2:] = count
    off = layout['time']
    nsec = column(off + 4, 4, '<u4')[:, 0]
    if np.any(nsec >= 1_000_000_000):
        return False
    points.t[2:] = column(off, 4, '<i4')[:, 0] + nsec * 1e-9
    r.pos = start + (n - 2) * stride
    return True


_LABELS = ('positions', 'velocities', 'accelerations')


class _Points:
    """Per-point values gathered into (n, j) arrays one point at a time (a Python loop that
    lets other threads run), with each point's count kept for the checks.
    """

    def __init__(self, n: int, j: int) -> None:
        self.t = np.empty(n)
        self.j = j
        self.values = {label: np.zeros((n, j)) for label in _LABELS}
        self.lengths = {label: np.zeros(n, dtype=np.int64) for label in _LABELS}

    def put(self, label: str, i: int, v) -> None:
        self.lengths[label][i] = len(v)
        if len(v) == self.j:
            self.values[label][i] = v


def trajectory_to_arrays(msg: JointTrajectory,
                         expected_names: Optional[Sequence[str]] = None,
                         require_increasing: bool = True) -> JointTrajectoryArrays:
    """Decode and validate a JointTrajectory (raises ContractError naming point and field).

    With ``expected_names`` the joints must be exactly those (any order); the arrays come back in
    the expected order. Velocities/accelerations are returned only when every point has them.
    """
    if len(msg.points) > MAX_TRAJECTORY_POINTS:
        raise ContractError(f'trajectory of {len(msg.points)} points is above the limit of '
                            f'{MAX_TRAJECTORY_POINTS} points')
    points = _Points(len(msg.points), len(msg.joint_names))
    for i, p in enumerate(msg.points):
        points.t[i] = duration_to_seconds(p.time_from_start)
        for label in _LABELS:
            points.put(label, i, getattr(p, label))
    return _arrays(list(msg.joint_names), points, expected_names, require_increasing)


def _arrays(names: list[str], points: _Points, expected_names: Optional[Sequence[str]],
            require_increasing: bool) -> JointTrajectoryArrays:
    """Validate decoded points into arrays in the expected joint order."""
    t = points.t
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
    if len(t) == 0:
        raise ContractError('trajectory has no points')
    j = len(names)
    out = {}
    for label in _LABELS:
        lengths = points.lengths[label]
        bad = np.flatnonzero((lengths != j) & ((lengths != 0) | (label == 'positions')))
        if bad.size:
            i = int(bad[0])
            raise ContractError(f'point {i}: {lengths[i]} {label} for {j} joints')
        if label != 'positions' and np.any(lengths == 0):
            out[label] = None
        else:
            out[label] = points.values[label][:, order]
    if require_increasing:
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            k = int(bad[0]) + 1
            raise ContractError(f'time_from_start not strictly increasing at point {k} '
                                f'({t[k]:.9f} s after {t[k - 1]:.9f} s)')
    return JointTrajectoryArrays(names=tuple(names), t=t, **out)
