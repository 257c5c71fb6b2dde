"""Moves of the arm from one posture to another that the driver's guard accepts (the job's
moves to a pass's start; seed 001 §7.3: the arm keeps Distmin from the channel's walls).

A straight joint-space move can cut into Distmin where both ends lie close to a wall (the
elbow held at Distmin at the end of one pass and the start of the next). Then the move goes
by the rail: out along it, across to the target posture shifted by the same rail offset, and
back, the offset the smallest of a few tried that keeps every point clear, checked with the
driver's own check (:func:`roboturb_sim.guard.check_motion`) on the segments the driver runs.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from roboturb_description.kernels import link_frames_into
from roboturb_description.model import limit_arrays, roboturb_model
from roboturb_description.scene import scene_parameter
from roboturb_msgs_py.interpolation import trajectory_segments
from roboturb_sim.driver import DriverSettings
from roboturb_sim.dynamics import roboturb_dynamics
from roboturb_sim.guard import check_motion, guard_geometry, min_clearance

RAIL_OFFSETS = (0.02, -0.02, 0.05, -0.05, 0.1, -0.1, 0.2, -0.2)   # m, tried in this order


class NoClearMove(RuntimeError):
    """No move of this kind keeps the arm clear; the message says how close each came."""


def _legs(postures: list[np.ndarray], vmax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times (N,) and positions (N, 7) through the postures, at rest at each (a leg lasts
    at least 2 s and 2.5 x its largest joint step at the velocity limit).
    """
    t, now = [], 0.0
    for a, b in zip(postures[:-1], postures[1:]):
        now += max(2.0, 2.5 * float(np.max(np.abs(b - a) / vmax)))
        t.append(now)
    return np.array(t), np.array(postures[1:])


def clear_move(q_from: np.ndarray, q_to: np.ndarray, scene_file: str = ''
               ) -> tuple[np.ndarray, np.ndarray]:
    """A move from q_from to q_to (7,) at rest at each point: (times (N,) from 0, positions
    (N, 7)), straight in joint space when that keeps clear, else by the rail; raises
    NoClearMove.
    """
    kin = roboturb_model()
    lim = limit_arrays(kin)
    scene = scene_parameter(scene_file)
    q_from, q_to = np.asarray(q_from, float), np.asarray(q_to, float)
    candidates = [[q_from, q_to]]
    for d in RAIL_OFFSETS:
        shift = np.zeros(7)
        shift[0] = d
        candidates.append([q_from, q_from + shift, q_to + shift, q_to])
    if scene is None:
        return _legs(candidates[0], lim['velocity'])
    geometry = guard_geometry(scene, kin)
    arm = roboturb_dynamics().arrays()
    limits = (lim['lower'], lim['upper'], lim['velocity'], lim['acceleration'])
    threshold = scene.distmin - DriverSettings().guard_tolerance
    found: list[str] = []
    for postures in candidates:
        t, q = _legs(postures, lim['velocity'])
        times = np.concatenate([[0.0], t])
        path = np.vstack([q_from, q])
        z = np.zeros_like(path)
        coeffs = trajectory_segments(times, path, z, z)
        violation = _check(times, coeffs, arm, geometry, limits, threshold, q_from)
        if violation is None:
            return t, q
        found.append(violation)
    raise NoClearMove('no move from the current posture to the start keeps the arm clear: '
                      + '; '.join(found[:3]))


def _check(times, coeffs, arm, geometry, limits, threshold, q_from) -> Optional[str]:
    """The driver's check of a move (None if it passes); an arm that starts nearer than the
    threshold may not come nearer than it starts.
    """
    R, p = np.empty((7, 3, 3)), np.empty((7, 3))
    link_frames_into(arm.oR, arm.op, arm.ax, arm.prism, np.asarray(q_from, float), R, p)
    now, _ = min_clearance(R, p, geometry.arrays())
    v, _ = check_motion(times, coeffs, arm, geometry, limits, threshold,
                        start_threshold=float(now) - 1e-6)
    return None if v is None else v.reason
