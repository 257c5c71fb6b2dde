"""The Roboturb solver's state and records: the layout of the joint vector (robot, trajectory
chain, circuit 2's chain), the state a step changes and saves, and the per-point records a
solve fills (in Python, or through the compiled runs' arrays).
"""

from __future__ import annotations

import math
import operator
from typing import TYPE_CHECKING, Optional

import numpy as np

from roboturb_description.transforms import inv_h, rxyz_angles, rxyz_angles_batch

from . import roboturb_kernel

if TYPE_CHECKING:
    from .roboturb import RoboturbIK

MODE_FREE, MODE_COLLISION = 0, 1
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
I_CARRIAGE_PY = 14          # circuit 2, free mode: the carriage chain's p_y (eq. 7.1)
I_COLLISION_PZ = 15         # circuit 2, collision mode: the distance p_z (eq. 4.22)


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
    elbow's, the held pair, iterations, the free trial's distance and joints, N_s, wall time.
    """

    def __init__(self, n: int, P: int, W: int) -> None:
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
        self.ns = np.zeros(n, dtype=np.int64)
        self.kernel_records = roboturb_kernel.Records(
            self.q, self.cp, self.cr, self.it, self.mode, self.Ns, self.D, self.d, self.pair,
            self.dfree, self.qfree)

    def point(self, ik: 'RoboturbIK', st: 'SolverState', i: int, pos: float, rot: float) -> None:
        """Point i's records from the state after its step."""
        self.q[i] = st.q[Q_ROBOT]
        self.cp[i], self.cr[i] = pos, rot
        self.mode[i] = st.kind
        if ik.walls:
            self.D[i] = ik.distances(st.B)
            self.d[i] = self.D[i, 0].min()
            if st.kind == MODE_COLLISION:
                self.pair[i] = st.pair
                if st.D_free is not None:
                    self.dfree[i] = st.D_free[st.pair]
            if st.D_free is not None:
                self.qfree[i] = st.q_free
            if st.schedule is not None and i >= st.scheduled_to and st.kind == MODE_FREE:
                st.d_free[i] = self.D[i]
        self.Ns[i] = st.Ns


class WallRecords:
    """What :func:`roboturb_kernel.wall_run` writes: the solve's per-point records, the state
    before each point (hist_*: smooth activation's rewind targets) and each point's free
    trial (its distances, whether it converged).
    """

    def __init__(self, n: int, rec: 'PathRecords') -> None:
        self.qfree = rec.qfree
        P, W = rec.D.shape[1:]
        self.hist_q = np.empty((n, N_STATE))
        self.hist_B = np.empty((n, 8, 4, 4))
        self.hist_Ns = np.empty((n, 12, 12))
        self.hist_ints = np.empty((n, 1), dtype=np.int64)
        self.hist_floats = np.empty((n, 2))
        self.trial_D = np.empty((n, P, W))
        self.trial_ok = np.zeros(n, dtype=np.bool_)
        k = roboturb_kernel
        self.kernel_out = (rec.kernel_records,
                           k.History(self.hist_q, self.hist_B, self.hist_Ns, self.hist_ints,
                                     self.hist_floats),
                           k.Trials(self.trial_D, self.trial_ok))

    def run_state(self, st: 'SolverState') -> tuple['WallRecords', dict]:
        """What stays over a run (the mode, its chain, the rail offset), for :meth:`snapshot`."""
        return self, dict(zip(st._KEPT, st._get_kept(st)))

    def snapshot(self, kept: dict, k: int) -> dict:
        """The state before point k of a run, as :meth:`SolverState.save` gives it (the last free
        trial's distances are left out: the step recomputes them).
        """
        last = self.hist_floats[k, 0]
        return {**kept, 'q': self.hist_q[k], 'B': self.hist_B[k], 'Ns': self.hist_Ns[k],
                'skip_free': int(self.hist_ints[k, 0]),
                'last_d_free': None if math.isnan(last) else float(last),
                'target': float(self.hist_floats[k, 1]), 'frac': 1.0, 'D_free': None}


class SolverState:
    """The solver's state: joint values q (N_STATE,) laid out as Q_ROBOT, Q_TRAJ, Q_CHAIN."""

    def __init__(self, T_nominal: np.ndarray) -> None:
        self.q = np.zeros(N_STATE)
        self.T_tb = np.eye(4)
        self.T_tb[:3, :3] = T_nominal[:3, :3]    # angles near 0: far from ry = +-pi/2
        self.kind = MODE_FREE
        self.Ns = np.zeros((12, 12))
        self.B = np.zeros((8, 4, 4))
        # scratch buffers of the free-mode trial (Fig. 7.7), swapped in when it is kept
        self.trial_q = np.zeros(N_STATE)
        self.trial_Ns = np.zeros((12, 12))
        self.trial_B = np.zeros((8, 4, 4))
        self.skip_free = 0                       # collision points before the next free trial
        self.pair = (0, 0)                       # (monitored point, wall) of the collision chain
        self.snapshot: dict = {}
        self.rail_offset = 0.0                   # tool along the long direction minus rail
        self.target = 0.03                       # distance the collision chain holds, m
        self.allowed = np.zeros((0, 0))          # closest each pair may come this step, m
        self.use_walls = True                    # False: free mode only (a look-ahead pass)
        # (N, P, W) smooth activation's distance to keep per point, m (None: abrupt switch)
        self.schedule: Optional[np.ndarray] = None
        self.scheduled_to = 0                    # points before this have their schedule
        self.d_free = np.zeros((0, 0, 0))        # (N, P, W) free distances known, m
        self.frac = 1.0                          # share of the point's step (sub-steps)
        self.D_free: Optional[np.ndarray] = None  # distances after the step's free trial
        self.q_free = np.zeros(7)                # the robot joints of that trial
        self.fixed: dict[int, bool] = {}         # monitored points the self-motion cannot move
        # circuit 2 (set by RoboturbIK._set_mode): base frame, end body and its frame (the
        # primary/secondary split follows from kind: RoboturbIK._kernel_net)
        self.T_cb, self.end2, self.T_c2 = np.eye(4), 0, np.eye(4)
        self.last_d_free: Optional[float] = None

    # what :meth:`save` keeps: the arrays the steps change in place (copied), and the rest
    # by reference (replaced, never changed in place); the trial buffers are scratch
    _COPIED = ('q', 'B', 'Ns')
    _KEPT = ('kind', 'pair', 'T_cb', 'end2', 'T_c2', 'skip_free', 'rail_offset', 'target',
             'last_d_free', 'frac', 'allowed', 'D_free', 'q_free')

    _get_kept = operator.attrgetter(*_KEPT)

    def save(self) -> dict:
        """A copy of the state, for :meth:`restore`."""
        saved = dict(zip(self._KEPT, self._get_kept(self)))
        saved['q'], saved['B'], saved['Ns'] = self.q.copy(), self.B.copy(), self.Ns.copy()
        return saved

    def restore(self, saved) -> None:
        """Back to a :meth:`save`, or to ((records, kept), point) of a compiled run."""
        if isinstance(saved, tuple):
            (rec, kept), point = saved
            saved = rec.snapshot(kept, point)
        for k, v in saved.items():
            setattr(self, k, v.copy() if k in self._COPIED else v)
