"""A commanded joint trajectory as the driver executes it: validated points, their polynomial
segments (as joint_trajectory_controller interpolates: quintic with positions, velocities and
accelerations, cubic with positions and velocities, linear with positions), and the segment
from the current state to the first point, made when the trajectory is committed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from roboturb_msgs_py.interpolation import segment_coefficients, trajectory_segments


class TrajectoryRejected(ValueError):
    """A trajectory the driver refuses; the message gives the reason."""


@dataclass
class Limits:
    """Joint limits (n,): positions, velocities, efforts, accelerations (m or rad, per s,
    per s^2; N or N m).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray
    acceleration: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        if self.acceleration is None:
            self.acceleration = np.full(len(self.lower), np.inf)


@dataclass
class Plan:
    """An accepted trajectory as polynomial segments: start times (S + 1,), coefficients
    (S, 6, n); times in simulated seconds.
    """

    times: np.ndarray
    coeffs: np.ndarray
    final: np.ndarray

    @property
    def end(self) -> float:
        return float(self.times[-1])


@dataclass
class Prepared:
    """A validated trajectory whose segments between its points are computed (absolute times):
    times (N + 1,), coeffs (N, 6, n); slot k of both is filled in by :func:`commit_plan` with
    the segment from the state at acceptance to point k.
    """

    times: np.ndarray
    coeffs: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    order: int
    start: float = 0.0          # absolute time of time_from_start = 0
    on_commit: bool = False     # start counts from the commit (a zero stamp: "now")


def prepare_plan(t: np.ndarray, q: np.ndarray, qd: Optional[np.ndarray],
                 qdd: Optional[np.ndarray]) -> Prepared:
    """The segments between consecutive points (absolute times t), vectorized; the work of
    acceptance that does not depend on the current state.
    """
    order = 5 if (qd is not None and qdd is not None) else (3 if qd is not None else 1)
    V = qd if qd is not None else np.zeros_like(q)
    A = qdd if qdd is not None else np.zeros_like(q)
    n = q.shape[1]
    coeffs = np.empty((len(t), 6, n))
    if len(t) > 1:
        coeffs[1:] = trajectory_segments(t, q, qd, qdd)
    return Prepared(np.concatenate([[np.nan], t]), coeffs, q, V, A, order)


def hold_plan(q: np.ndarray, t: float, duration: float) -> Plan:
    """A plan that stays at q from t for ``duration`` s."""
    q = np.asarray(q, float)
    c = np.zeros((1, 6, len(q)))
    c[0, 0] = q
    return Plan(np.array([t, t + duration]), c, q.copy())


def commit_plan(p: Prepared, t_now: float, q_now, qd_now, qdd_now) -> Plan:
    """The plan from the state at t_now: a segment from it to the first point after t_now,
    then the prepared segments (views, no copy). Points at or before t_now are passed.
    """
    t = p.times[1:]
    k = int(np.searchsorted(t, t_now + 1e-12, side='right'))
    n = p.q.shape[1]
    if k == len(t):
        c = segment_coefficients(t_now, q_now, np.zeros(n), np.zeros(n), t_now + 1e-3,
                                 p.q[-1], np.zeros(n), np.zeros(n), 5)
        return Plan(np.array([t_now, t_now + 1e-3]), c[None], p.q[-1].copy())
    p.times[k] = t_now
    p.coeffs[k] = segment_coefficients(t_now, q_now, qd_now, qdd_now, t[k], p.q[k], p.v[k],
                                       p.a[k], p.order)
    return Plan(p.times[k:], p.coeffs[k:], p.q[-1].copy())
