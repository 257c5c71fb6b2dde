"""Classic redundancy resolution, for comparison on the same robot and path (seed 001, ch. 3).

Each method maps the task error of the current posture to a joint step; the steps are iterated
per waypoint until the pose error is below ``tol`` (closed loop), so every method follows the
path as accurately as the Davies solver and what differs is the joint-space solution. Terms
that are rates (the null-space gradient, eq. 3.30's secondary velocity) enter once per waypoint,
at its first iteration; position-level constraints (the rail rule of 3.29 and 3.34-3.35, h(q)
of 3.40) are closed at every iteration. J is the
6 x 7 geometric Jacobian (omega; v of the torch tip), e the pose error (rotation vector;
position), and the secondary task, where a method has one, is the Davies solver's own rule out
of collision (§7.1, eq. 7.1): the carriage's position along the rail follows the projection of
the tool's displacement on the long direction, s(q) = s_0 + d . (p - p_0), J_s = ds/dq (1 x 7).

=====================  =========================================================  ==========
method                 joint step                                                 seed 001
=====================  =========================================================  ==========
pinv                   J+ e + (I - J+ J) k_a (dw/dq)^T, w = -1/2 sum(((q - q_mid)  3.25, 3.26
                       / range)^2) (k_a = 0: minimum norm)
task_priority          J+ e + (J_s N)+ (e_s - J_s J+ e), N = I - J+ J              3.29
task_priority_robust   J+ e + N J_s+ e_s                                          3.30
dls                    J^T (J J^T + alpha^2 I)^-1 e                               3.32
weighted_dls           (J^T W1 J + W2)^-1 J^T W1 e                                3.33
decomposition          rail from the secondary task, J_m^-1 (e - J_r qdot_r)      3.34, 3.35
extended_jacobian      [J; dh/dq]^-1 [e; h_0 - h(q)], h(q) = sum q_i^2            3.36-3.40
=====================  =========================================================  ==========

Corrections to the seed's prints: eq. 3.29 reads (v_s - J_s J_p+) where the product needs the
primary velocity, (v_s - J_s J_p+ v_p); eq. 3.32 reads J^T (J^T J + alpha^2 I)^-1, whose sizes do
not match for a 6 x 7 J (the damped inverse is J^T (J J^T + alpha^2 I)^-1). Eq. 3.33's weights:
W1 = diag(L^2 I3, I3) with L a characteristic length (rad and m made commensurate), W2 =
alpha^2 diag(1/range^2) (the joints scaled by their ranges).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from roboturb_description.transforms import rotation_vector

from .network import KinematicNetwork
from .roboturb import RoboturbIK
from .screws import cross

# the methods whose secondary task is a function of the posture: repeatable on closed paths
CYCLIC = ('task_priority', 'decomposition', 'extended_jacobian')
METHODS = ('pinv', 'task_priority', 'task_priority_robust', 'dls', 'weighted_dls',
           'decomposition', 'extended_jacobian')
EQUATION = {'pinv': '3.25-3.26', 'task_priority': '3.29', 'task_priority_robust': '3.30',
            'dls': '3.32', 'weighted_dls': '3.33', 'decomposition': '3.34-3.35',
            'extended_jacobian': '3.36-3.40'}


@dataclass
class BaselineResult:
    q: np.ndarray
    max_pose_error: float
    iterations: np.ndarray
    wall_s: float = 0.0
    failed_at: Optional[int] = None
    reason: str = ''


@dataclass
class _Task:
    """What one iteration sees: J (6, 7), pose error e (6,), J_s (1, 7), e_s (1,), q (7,)."""

    J: np.ndarray
    e: np.ndarray
    Js: np.ndarray
    es: np.ndarray
    q: np.ndarray
    first: bool         # the waypoint's first iteration: rate-level terms enter here only


class ClassicIK:
    """The chapter-3 methods on the Roboturb (``method`` one of :data:`METHODS`)."""

    def __init__(self, ik: RoboturbIK, method: str = 'pinv', ka: float = 0.0,
                 alpha: float = 0.01, length: float = 0.3, tol: float = 1e-10,
                 max_iter: int = 30) -> None:
        if method not in METHODS:
            raise ValueError(f'method must be one of {METHODS}, got {method!r}')
        self.ik, self.method, self.ka, self.alpha = ik, method, ka, alpha
        self.tol, self.max_iter = tol, max_iter
        m = ik.model
        self.net = KinematicNetwork(m.joints, m.root, np.zeros(7))
        lim = [m.limits[j.name] for j in m.joints]
        self.q_mid = np.array([(x.lower + x.upper) / 2 for x in lim])
        self.q_range = np.array([x.upper - x.lower for x in lim])
        self.W1 = np.diag([length ** 2] * 3 + [1.0] * 3)
        self.W2 = alpha ** 2 * np.diag(1.0 / self.q_range ** 2)
        self.long = ik.settings.long_direction
        # carriage position along the long direction: s(q) = d . (origin + q_1 axis)
        rail = m.joints[0]
        if rail.kind != 'P':
            raise ValueError('the first joint must be the prismatic rail')
        self.Js = np.zeros((1, 7))
        self.Js[0, 0] = float(self.long @ (rail.origin[:3, :3] @ rail.axis))
        self._step: Callable[[_Task], np.ndarray] = getattr(self, f'_{method}')

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J (6, 7) mapping joint rates to (omega; v_tool), T_base_tool)."""
        L = self.net.local_transforms(q)
        T = self.net.body_poses(q, L)
        R, p = T[1:, :3, :3], T[1:, :3, 3]
        w = np.einsum('nij,nj->ni', R, self.net.axes)
        Tt = T[-1] @ self.ik.model.T_tool
        J = np.empty((6, 7))
        prism = self.net.is_p
        J[:3] = np.where(prism[:, None], 0.0, w).T
        # velocity of the tool point: v = omega x (p_tool - p_joint) (R), axis (P)
        J[3:] = np.where(prism[:, None], w, cross(w, Tt[:3, 3] - p)).T
        return J, Tt

    # --- the methods: joint step from the task errors ----------------------------------------
    def _pinv(self, k: _Task) -> np.ndarray:
        Jp = np.linalg.pinv(k.J)
        dq = Jp @ k.e
        if self.ka and k.first:
            grad = -(k.q - self.q_mid) / self.q_range ** 2          # (dw/dq)^T, eq. 3.26
            dq += (np.eye(7) - Jp @ k.J) @ (self.ka * grad)
        return dq

    def _task_priority(self, k: _Task) -> np.ndarray:
        Jp = np.linalg.pinv(k.J)
        N = np.eye(7) - Jp @ k.J
        dq = Jp @ k.e
        return dq + np.linalg.pinv(k.Js @ N) @ (k.es - k.Js @ dq)

    def _task_priority_robust(self, k: _Task) -> np.ndarray:
        Jp = np.linalg.pinv(k.J)
        if not k.first:
            return Jp @ k.e
        return Jp @ k.e + (np.eye(7) - Jp @ k.J) @ (np.linalg.pinv(k.Js) @ k.es)

    def _dls(self, k: _Task) -> np.ndarray:
        return k.J.T @ np.linalg.solve(k.J @ k.J.T + self.alpha ** 2 * np.eye(6), k.e)

    def _weighted_dls(self, k: _Task) -> np.ndarray:
        JW = k.J.T @ self.W1
        return np.linalg.solve(JW @ k.J + self.W2, JW @ k.e)

    def _decomposition(self, k: _Task) -> np.ndarray:
        dq = np.empty(7)
        dq[0] = k.es[0] / k.Js[0, 0]              # the secondary joint: the rail (eq. 3.34)
        dq[1:] = np.linalg.solve(k.J[:, 1:], k.e - k.J[:, 0] * dq[0])    # eq. 3.35
        return dq

    def _extended_jacobian(self, k: _Task) -> np.ndarray:
        Je = np.vstack([k.J, 2.0 * k.q[None, :]])                          # eq. 3.39, 3.40
        return np.linalg.solve(Je, np.concatenate([k.e, [self.h0 - k.q @ k.q]]))

    # -----------------------------------------------------------------------------------------
    def solve(self, targets: np.ndarray, q_init: np.ndarray) -> BaselineResult:
        """Follow the poses from q_init (the first pose must be reached from q_init); the
        secondary task's origin (s_0, p_0) and the extended Jacobian's h_0 are taken at q_init.

        A singular step matrix (e.g. the extended Jacobian's algorithmic singularities) ends
        the run: ``failed_at`` names the point, ``q`` holds the points before it.
        """
        q = np.asarray(q_init, dtype=float).copy()
        _, T0 = self.jacobian(q)
        s0, p0 = float(self.Js[0] @ q), T0[:3, 3].copy()
        self.h0 = float(q @ q)
        out = np.empty((len(targets), 7))
        its = np.zeros(len(targets), dtype=int)
        worst = 0.0
        t0 = time.perf_counter()
        for i, T in enumerate(targets):
            s_goal = s0 + float(self.long @ (T[:3, 3] - p0))
            for it in range(self.max_iter):
                J, Tt = self.jacobian(q)
                e = np.concatenate([rotation_vector(T[:3, :3] @ Tt[:3, :3].T),
                                    T[:3, 3] - Tt[:3, 3]])
                err = float(max(np.linalg.norm(e[:3]), np.linalg.norm(e[3:])))
                if err <= self.tol:
                    break
                task = _Task(J, e, self.Js, np.array([s_goal - self.Js[0] @ q]), q, it == 0)
                try:
                    with np.errstate(all='raise'):
                        dq = self._step(task)
                except (np.linalg.LinAlgError, FloatingPointError) as exc:
                    return BaselineResult(out[:i], worst, its[:i], time.perf_counter() - t0,
                                          i, f'singular step matrix ({exc})')
                if not np.all(np.isfinite(dq)) or np.abs(dq).max() > 10.0:
                    return BaselineResult(out[:i], worst, its[:i], time.perf_counter() - t0,
                                          i, f'joint step of {np.abs(dq).max():.3g} (singular)')
                q = q + dq
            its[i] = it
            worst = max(worst, err)
            out[i] = q
        return BaselineResult(out, worst, its, time.perf_counter() - t0)
