"""The Roboturb solver's state and records: the layout of the joint vector (robot, trajectory
chain, circuit 2's chain), the state a step changes and saves, and the per-point records a
solve fills through the compiled runs' arrays.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from roboturb_description.transforms import inv_h, rxyz_angles, rxyz_angles_batch

from . import decision_state as ds
from . import roboturb_kernel
from .structs import RECORDS_FIELDS, Snap

MODE_FREE, MODE_COLLISION, MODE_TWO_PAIRS, MODE_ROLL = 0, 1, 2, 3
CHAIN_JOINTS = ('px', 'py', 'pz', 'rx', 'ry', 'rz')

# Layout of the solver state q (19,): the robot's joints 1-7, the trajectory 3P3R chain
# (px, py, pz, rx, ry, rz) and circuit 2's 3P3R chain (carriage or collision, same order).
N_ROBOT = 7
N_STATE = 19
Q_ROBOT = slice(0, 7)
Q_TRAJ = slice(7, 13)
Q_CHAIN = slice(13, 19)
Q_CHAIN_POS = slice(13, 16)
Q_CHAIN_ROT = slice(16, 19)
I_TRAJ_RY = 11              # the trajectory chain's ry (its representation singularity)
I_TRAJ_RZ = 12              # the trajectory chain's rz: the roll about the torch axis
I_ROLL_JOINT = 6            # joint 7, whose axis is the torch axis (roboturb.yaml, tool)
I_CARRIAGE_PY = 14          # circuit 2, free mode: the carriage chain's p_y (eq. 7.1)
I_COLLISION_PZ = 15         # circuit 2, collision mode: the distance p_z (eq. 4.22)
# The three-circuit networks' state (25,): the above, then circuit 3's collision chain
N_STATE_TWO = 25
I_COLLISION2_PZ = 21        # circuit 3, two pairs held: the second distance p_z


def wrap_delta(d: np.ndarray) -> np.ndarray:
    d = d.copy()
    d[3:] = (d[3:] + np.pi) % (2 * np.pi) - np.pi
    return d


def close_3p3r(T_base: np.ndarray, T_end: np.ndarray) -> np.ndarray:
    """3P3R joint values (px, py, pz, rx, ry, rz) putting the chain's end frame on T_end."""
    T = inv_h(T_base) @ T_end
    return np.array([T[0, 3], T[1, 3], T[2, 3], *rxyz_angles(T[:3, :3])])


def close_3p3r_batch(T_base: np.ndarray, T_end: np.ndarray) -> np.ndarray:
    """Vectorized :func:`close_3p3r` for (N, 4, 4) end frames -> (N, 6)."""
    T = inv_h(T_base)[None] @ T_end
    return np.column_stack([T[:, :3, 3], rxyz_angles_batch(T[:, :3, :3])])


class PathRecords:
    """Per point of a path (N): the joints, closure errors, mode, distances (P, W) and the
    elbow's, the held pair(s), iterations, the free trial's distance and joints, N_s (and the
    two-pair network's, where ``two_pairs``: two pairs can be held), wall time.
    """

    def __init__(self, n: int, P: int, W: int, two_pairs: bool = False) -> None:
        self.q = np.empty((n, 7))
        self.cp, self.cr = np.empty(n), np.empty(n)
        self.mode = np.empty(n, dtype=np.uint8)
        self.d = np.full(n, np.nan)
        self.D = np.full((n, P, W), np.nan)
        self.pair = np.full((n, 2), -1, dtype=np.int16)
        self.it = np.zeros(n, dtype=np.int32)
        self.dfree = np.full(n, np.nan)
        self.qfree = np.full((n, 7), np.nan)
        self.Ns = np.empty((n, 12, 12))
        self.pair2 = np.full((n, 2), -1, dtype=np.int16)
        self.Ns2 = np.full((n if two_pairs else 0, 18, 18), np.nan)
        self.ns = np.zeros(n, dtype=np.int64)
        self.kernel_records = roboturb_kernel.new_records(tuple(
            getattr(self, name) for name in RECORDS_FIELDS))

    def copy_point(self, other: 'PathRecords', i: int, k: int) -> None:
        """Point i's records from ``other``'s point k (but its iterations and time)."""
        for name in ('q', 'cp', 'cr', 'mode', 'd', 'D', 'pair', 'dfree', 'qfree', 'Ns', 'pair2'):
            getattr(self, name)[i] = getattr(other, name)[k]
        if len(self.Ns2) and len(other.Ns2):
            self.Ns2[i] = other.Ns2[k]


def new_snaps(k: int) -> Snap:
    """K copies of a state (:class:`structs.Snap`): a path's rewind targets."""
    return ds.new_snaps(k, N_STATE, N_ROBOT + 1, 12)


class SolverState:
    """The solver's state: joint values q (N_STATE,) laid out as Q_ROBOT, Q_TRAJ, Q_CHAIN, the
    body poses B and N_s, the mode (:class:`decision_state.Mode`) and the networks of the two
    circuits (free: the carriage chain; collision: the chain of the held pair, set by the
    decision), for P monitored points.
    """

    def __init__(self, T_nominal: np.ndarray, points: int = 1) -> None:
        self.q = np.zeros(N_STATE)
        self.T_tb = np.eye(4)
        self.T_tb[:3, :3] = T_nominal[:3, :3]    # angles near 0: far from ry = +-pi/2
        self.Ns = np.zeros((12, 12))
        self.B = np.zeros((N_ROBOT + 1, 4, 4))
        ints = np.zeros(ds.N_INTS, dtype=np.int64)
        ints[ds.USE_WALLS] = 1
        # the collision chain's target distance (m) and the share of a sub-step
        floats = np.array([np.nan, 0.03, 1.0])
        self.mode = ds.new_mode(ints, floats, np.full(points, -1, dtype=np.int64))
        self.net_f = self.net_c = None           # RoboturbIK.attach
        self.net_2 = self.net_r = None           # three circuits, or net_c: none possible
        self.rail_offset = 0.0                   # tool along the long direction minus rail
        # (N, P, W) smooth activation's distance to keep per point, m (None: abrupt switch)
        self.schedule: Optional[np.ndarray] = None
        self.scheduled_to = 0                    # points before this have their schedule
        self.d_free = np.zeros((0, 0, 0))        # (N, P, W) free distances known, m

    @property
    def kind(self) -> int:
        """MODE_FREE, MODE_COLLISION, MODE_TWO_PAIRS or MODE_ROLL."""
        return int(self.mode.ints[ds.KIND])

    @property
    def pair(self) -> tuple[int, int]:
        """(monitored point, wall) the collision chain holds."""
        return int(self.mode.ints[ds.PAIR_P]), int(self.mode.ints[ds.PAIR_W])

    def hold(self, pair: tuple[int, int]) -> None:
        """The mode says: circuit 2 is the collision chain of ``pair``."""
        self.mode.ints[ds.KIND] = MODE_COLLISION
        self.mode.ints[ds.PAIR_P], self.mode.ints[ds.PAIR_W] = pair

    @property
    def nets(self) -> tuple:
        """(free, collision, two pairs, the roll's hold): the networks the decision runs on."""
        return self.net_f, self.net_c, self.net_2, self.net_r

    @property
    def T_cb(self) -> np.ndarray:
        """The collision chain's base frame (4, 4)."""
        return self.net_c.T_base[1]

    @property
    def use_walls(self) -> bool:
        return bool(self.mode.ints[ds.USE_WALLS])

    @use_walls.setter
    def use_walls(self, value: bool) -> None:
        self.mode.ints[ds.USE_WALLS] = int(value)

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, B, Ns): what the compiled steps change in place."""
        return self.q, self.B, self.Ns

    def save(self) -> tuple[Snap, int]:
        """A copy of the state, for :meth:`restore`."""
        snap = new_snaps(1)
        ds.save(snap, 0, self.state, self.mode, self.net_c)
        return snap, 0

    def restore(self, saved: tuple[Snap, int]) -> None:
        """Back to a :meth:`save`, or to (history, point) of a compiled run."""
        snaps, k = saved
        ds.restore(snaps, k, self.state, self.mode, self.net_c)
