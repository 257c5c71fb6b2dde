"""Numerical integration of closed chains with closure-error control (seed 001, chapter 6).

Euler's update with the error chain (eq. 6.16)::

    q_s(t+1) = q_s(t) - N_s^-1 (N_p dq_p + N_e K_e q_e dt)

and the iteration of Algorithm 2 (eq. 6.17, dq_p = 0) until every circuit's closure error is
below the tolerance or an iteration cap is reached. ``ke_dt`` is the product K_e dt (scalar gain
times identity): the seed's best choice K_e = I/dt is ``ke_dt = 1``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .network import Evaluation, KinematicNetwork, Partition


class ClosureError(RuntimeError):
    """The closure iteration failed (cap reached, singular N_s, divergence)."""


@dataclass
class ClosureSettings:
    """Gains and stopping rule of Algorithm 2."""

    ke_dt: float = 1.0
    tol: float = 1e-10
    max_iter: int = 10

    def __post_init__(self) -> None:
        if not (np.isfinite(self.ke_dt) and 0.0 < self.ke_dt < 2.0):
            raise ValueError(f'ke_dt (K_e dt) must be in (0, 2) for a stable error decay, '
                             f'got {self.ke_dt}')
        if not (np.isfinite(self.tol) and self.tol > 0):
            raise ValueError(f'tol must be positive, got {self.tol}')
        if int(self.max_iter) < 1:
            raise ValueError(f'max_iter must be >= 1, got {self.max_iter}')


def closure_norm(ev: Evaluation) -> float | np.ndarray:
    """Largest closure error over circuits: max(|p_e| m, |r_e| rad); one per configuration of
    a stack (an array with the stack's leading dimensions).
    """
    pos, rot = ev.closure_errors()
    e = np.maximum(pos.max(axis=-1, initial=0.0), rot.max(axis=-1, initial=0.0))
    return float(e) if np.ndim(e) == 0 else e


def euler_step(part: Partition, q: np.ndarray, dq_p: np.ndarray, ev: Evaluation,
               ke_dt: Optional[float | np.ndarray]) -> np.ndarray:
    """One Euler update from the state evaluated in ``ev`` (eq. 6.16; eq. 6.5 if ke_dt is None).

    For a stack of configurations q (..., n) evaluated in ``ev``: dq_p (..., p) and ke_dt a
    float or (...,), one gain per configuration.
    """
    Ns, Np = part.split(ev.N)
    rhs = Np @ dq_p[..., None]
    if ke_dt is not None:
        qe = ev.qe.reshape(ev.qe.shape[:-2] + (-1,))
        rhs = rhs + ev.Ne @ (np.asarray(ke_dt)[..., None] * qe)[..., None]
    try:
        dq_s = np.linalg.solve(Ns, rhs)[..., 0]
    except np.linalg.LinAlgError:
        raise ClosureError('N_s is singular') from None
    out = q.copy()
    out[..., part.p] += dq_p
    out[..., part.s] -= dq_s
    return out


def integrate_step(net: KinematicNetwork, part: Partition, q: np.ndarray, dq_p: np.ndarray,
                   ev: Evaluation, settings: ClosureSettings,
                   iterations: Optional[int] = None) -> tuple[np.ndarray, Evaluation, int]:
    """Algorithm 2 for one primary displacement: eq. 6.16, then eq. 6.17 until closed.

    ``ev`` is the evaluation at q (the previous point's final state). With ``iterations`` given,
    exactly that many updates are made (for studies such as Fig. 6.4); otherwise updates continue
    until the closure error is <= settings.tol, raising ClosureError at settings.max_iter.
    Returns the new q, its evaluation and the number of updates.
    """
    q = euler_step(part, q, dq_p, ev, settings.ke_dt)
    ev = net.evaluate(q)
    k = 1
    zero = np.zeros(len(part.p))
    while True:
        err = closure_norm(ev)
        if not np.isfinite(err):
            raise ClosureError('closure error is not finite (diverged)')
        if iterations is not None:
            if k >= iterations:
                return q, ev, k
        elif err <= settings.tol:
            return q, ev, k
        elif k >= settings.max_iter:
            raise ClosureError(f'closure error {err:.3e} above tolerance {settings.tol:.1e} '
                               f'after {k} iterations')
        q = euler_step(part, q, zero, ev, settings.ke_dt)
        ev = net.evaluate(q)
        k += 1
