"""From a weld plan (the /roboturb/plan fields) to joint trajectories per layer, and their files.

No ROS imports: the IK node and the end-to-end job call these functions.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from roboturb_description.model import limit_arrays
from roboturb_description.transforms import pose_from_axes

from .joint_files import write_csv, write_dat
from .roboturb import IKError, IKResult, RoboturbIK
from .timing import retime


@dataclass
class LayerSolution:
    layer: int
    rows: np.ndarray        # indices of the layer's points in the plan
    result: IKResult
    seconds: float
    stretched: int = 0      # segments slowed down to respect the joint limits
    delay: float = 0.0      # s added to the layer's end by that


def plan_poses(plan: np.ndarray, press_depth: float = 0.0) -> np.ndarray:
    """Torch-tip poses (N, 4, 4) of plan points: z = (nx, ny, nz), x = (tx, ty, tz); the tip
    moved ``press_depth`` m along the torch axis, into the surface (a position-controlled tool
    pressed on it: the preload of a pen or a grinder is the depth times the contact stiffness).
    """
    def col(*names):
        return np.stack([plan[n] for n in names], axis=1).astype(float)
    axis = col('nx', 'ny', 'nz')
    return pose_from_axes(col('x', 'y', 'z') + press_depth * axis, axis, col('tx', 'ty', 'tz'))


def solve_layers(ik: RoboturbIK, plan: np.ndarray, layers: Sequence[int],
                 q_init: np.ndarray, margin: float = 0.8,
                 progress: Optional[Callable[[float], None]] = None,
                 press_depth: float = 0.0) -> list[LayerSolution]:
    """Solve each named layer from q_init; raises IKError naming layer, point, reason.
    ``press_depth``: see :func:`plan_poses`.

    The torch stands still at the first and last point and at every dwell (turn-around, arc
    on/off): those points get zero velocity and acceleration. Where the plan's times would ask
    more than ``margin`` of a joint's velocity or acceleration limit, the stretch is slowed down
    (:func:`roboturb_ik.timing.retime`), so what is returned is executable.
    """
    out = []
    limits = limit_arrays(ik.model)
    for layer in layers:
        rows = np.flatnonzero(plan['layer'] == layer)
        if rows.size < 2:
            raise IKError(f'the plan has {rows.size} points in this layer', layer=layer)
        t0 = time.perf_counter()
        poses = plan_poses(plan[rows], press_depth)
        r = ik.solve(poses, plan['t'][rows].astype(float), q_init, layer=layer)
        # the torch stands still at the layer's ends and during each dwell (two samples at the
        # same place): zero velocity and acceleration there, velocities elsewhere by differences
        still = np.flatnonzero(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1) < 1e-9)
        stop = np.unique(np.concatenate([[0, len(rows) - 1], still, still + 1]))
        try:
            timed = retime(r.t, r.q, limits['velocity'], limits['acceleration'], stop, margin)
        except ValueError as e:
            raise IKError(str(e), layer=layer) from None
        r.t, r.qd, r.qdd = timed.t, timed.qd, timed.qdd
        out.append(LayerSolution(layer, rows, r, time.perf_counter() - t0, timed.stretched,
                                 timed.delay))
        if progress is not None:
            progress(100.0 * len(out) / len(layers))
    return out


def _or_nan(a: Optional[np.ndarray], shape: tuple) -> np.ndarray:
    return np.full(shape, np.nan) if a is None else a


def write_layer_files(folder: Path, sol: LayerSolution, stem: Optional[str] = None,
                      counts_per_unit: Optional[Sequence[float]] = None) -> list[Path]:
    """The Roboturb .dat triple (SI, and encoder counts when given) and a CSV with a header."""
    stem = stem or f'layer_{sol.layer}'
    r = sol.result
    paths = write_dat(folder, stem, r.q, r.qd, r.qdd)
    if counts_per_unit is not None:
        paths += write_dat(folder, stem + '_counts', r.q, r.qd, r.qdd, counts_per_unit)
    csv = Path(folder) / f'{stem}.csv'
    write_csv(csv, {'t': r.t, 'q': r.q, 'qd': r.qd, 'qdd': r.qdd, 'closure_pos': r.closure_pos,
                    'closure_rot': r.closure_rot, 'cond': r.cond, 'mode': r.mode,
                    'elbow_distance': r.elbow_distance, 'iterations': r.iterations,
                    'active': _or_nan(r.active, (len(r.t), 2)),
                    'q_free_step': _or_nan(r.q_free_step, r.q.shape)})
    return paths + [csv]
