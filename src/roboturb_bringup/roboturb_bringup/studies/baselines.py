"""Classic redundancy resolution, for comparison on the same robot and path (seed 001, ch. 3).

Each method maps the task error of the current posture to a joint step; the steps are iterated
per waypoint until the pose error is below ``tol`` (closed loop), so every method follows the
path as accurately as the Davies solver and what differs is the joint-space solution. Terms
that are rates (the null-space gradient, eq. 3.30's secondary velocity) enter once per waypoint,
at its first iteration; position-level constraints (the rail rule of 3.29 and 3.34-3.35, the
extended Jacobian's h(q)) are closed at every iteration. J is the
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
extended_jacobian      [J; dh/dq]^-1 [e; -h(q)], h(q) = sum q_i^2 - h_0             3.36-3.40
extended_jacobian_     the same with h(q) = n(q)^T grad w(q): w's optimality along    3.36-3.39
scaled                 the self-motion n(q) (J n = 0), w = 1/2 sum(((q - q_mid) /
                       range)^2) dimensionless
=====================  =========================================================  ==========

The extended Jacobian as printed (eq. 3.40, h held at its start value h_0) mixes metres and
radians and keeps the posture on a sphere of joint space; [J; dh/dq] is singular wherever the
self-motion is tangent to that sphere (n . dh/dq = 0, an algorithmic singularity, §3.6.2), and
the closed lap meets one. ``extended_jacobian_scaled`` is the classical form that suits the
method (Baillieul's: the constraint is the optimality condition of a criterion, the criterion
in consistent units); from there the posture is a function of the pose (repeatable). The start
is first moved along its self-motion, the pose held, to the least w (``descend_self_motion``),
so the method tracks a minimum of w, not a maximum.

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

from roboturb_description.kernels import point_jacobian_into
from roboturb_description.transforms import rotation_error
from roboturb_ik.roboturb import RoboturbIK

# the methods whose secondary task is a function of the posture: repeatable on closed paths
CYCLIC = ('task_priority', 'decomposition', 'extended_jacobian', 'extended_jacobian_scaled')
METHODS = ('pinv', 'task_priority', 'task_priority_robust', 'dls', 'weighted_dls',
           'decomposition', 'extended_jacobian', 'extended_jacobian_scaled')
EQUATION = {'pinv': '3.25-3.26', 'task_priority': '3.29', 'task_priority_robust': '3.30',
            'dls': '3.32', 'weighted_dls': '3.33', 'decomposition': '3.34-3.35',
            'extended_jacobian': '3.36-3.40', 'extended_jacobian_scaled': '3.36-3.39'}
# the extended Jacobian's constraint h(q) = 0 for each of its forms (ClassicIK._constraint)
EXTENDED = ('extended_jacobian', 'extended_jacobian_scaled')
FD_STEP = 1e-6      # central differences of h(q) = n^T grad w (rad or m)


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
    """What one iteration sees: J (6, 7), pose error e (6,), J_s (1, 7), e_s (1,), q (7,),
    and the extended Jacobian's constraint h(q) (scalar) with its row dh/dq (7,).
    """

    J: np.ndarray
    e: np.ndarray
    Js: np.ndarray
    es: np.ndarray
    q: np.ndarray
    first: bool         # the waypoint's first iteration: rate-level terms enter here only
    h: float = 0.0
    dh: Optional[np.ndarray] = None


def pose_error(T_goal: np.ndarray, T_now: np.ndarray) -> np.ndarray:
    """(rotation vector; position error) (6,) from the pose T_now to T_goal (4, 4)."""
    return np.concatenate([rotation_error(T_goal[:3, :3], T_now[:3, :3]),
                           T_goal[:3, 3] - T_now[:3, 3]])


def null_vector(J: np.ndarray) -> np.ndarray:
    """The self-motion n (7,) of a 6 x 7 Jacobian, J n = 0, as its signed 6 x 6 minors
    (n_i = (-1)^i det J without column i): smooth in q, zero only where J loses rank.
    """
    return np.array([(-1) ** i * np.linalg.det(np.delete(J, i, axis=1))
                     for i in range(J.shape[1])])


class ClassicIK:
    """The chapter-3 methods on the Roboturb (``method`` one of :data:`METHODS`)."""

    def __init__(self, ik: RoboturbIK, method: str = 'pinv', ka: float = 0.0,
                 alpha: float = 0.01, length: float = 0.3, tol: float = 1e-12,
                 max_iter: int = 30) -> None:
        if method not in METHODS:
            raise ValueError(f'method must be one of {METHODS}, got {method!r}')
        self.ik, self.method, self.ka, self.alpha = ik, method, ka, alpha
        self.tol, self.max_iter = tol, max_iter
        m = ik.model
        # the chain as the one tool Jacobian takes it (kernels.point_jacobian_into)
        self.chain = (np.array([j.origin[:3, :3] for j in m.joints]),
                      np.array([j.origin[:3, 3] for j in m.joints]),
                      np.array([j.axis for j in m.joints]),
                      np.array([j.kind == 'P' for j in m.joints], dtype=np.int64))
        lim = [m.limits[j.name] for j in m.joints]
        self.q_mid = np.array([(x.lower + x.upper) / 2 for x in lim])
        self.q_range = np.array([x.upper - x.lower for x in lim])
        self.W1 = np.diag([length ** 2] * 3 + [1.0] * 3)
        self.W2 = alpha ** 2 * np.diag(1.0 / self.q_range ** 2)
        self.long = ik.settings.long_axis
        # carriage position along the long direction: s(q) = d . (origin + q_1 axis)
        rail = m.joints[0]
        if rail.kind != 'P':
            raise ValueError('the first joint must be the prismatic rail')
        self.Js = np.zeros((1, 7))
        self.Js[0, 0] = float(self.long @ (rail.origin[:3, :3] @ rail.axis))
        self._step: Callable[[_Task], np.ndarray] = getattr(self, f'_{method}')

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J (6, 7) mapping joint rates to (omega; v_tool), T_base_tool): the one tool
        Jacobian (rows (v; omega), :func:`roboturb_description.kernels.point_jacobian_into`)
        with its rows in this module's error order (omega; v).
        """
        T_tool = self.ik.model.T_tool
        R, p, J = np.empty((7, 3, 3)), np.empty((7, 3)), np.empty((6, 7))
        point_jacobian_into(*self.chain, np.asarray(q, dtype=float),
                            np.ascontiguousarray(T_tool[:3, 3]), R, p, J)
        T_base_last = np.eye(4)
        T_base_last[:3, :3], T_base_last[:3, 3] = R[-1], p[-1]
        return np.vstack([J[3:], J[:3]]), T_base_last @ T_tool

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
        Je = np.vstack([k.J, k.dh[None, :]])                                    # eq. 3.39
        return np.linalg.solve(Je, np.concatenate([k.e, [-k.h]]))             # eq. 3.37

    _extended_jacobian_scaled = _extended_jacobian

    def grad_w(self, q: np.ndarray) -> np.ndarray:
        """(dw/dq)^T (7,) of w = 1/2 sum(((q - q_mid) / range)^2)."""
        return (q - self.q_mid) / self.q_range ** 2

    def optimality(self, q: np.ndarray) -> float:
        """h(q) = n^T grad w with n the unit self-motion: zero where w is stationary along
        the self-motion (Baillieul's extended Jacobian).
        """
        n = null_vector(self.jacobian(q)[0])
        return float(n @ self.grad_w(q) / np.linalg.norm(n))

    def _constraint(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """The extended Jacobian's h(q) and dh/dq (7,) (eq. 3.36, 3.39)."""
        if self.method == 'extended_jacobian':
            return float(q @ q - self.h0), 2.0 * q                                # eq. 3.40
        d = FD_STEP * np.eye(7)
        dh = np.array([(self.optimality(q + d[i]) - self.optimality(q - d[i])) / (2 * FD_STEP)
                       for i in range(7)])
        return self.optimality(q), dh

    def descend_self_motion(self, q: np.ndarray, max_steps: int = 200,
                            largest: float = 0.1) -> np.ndarray:
        """The posture where w is least along q's self-motion (the pose held): steps of
        -h / |dh/dq . n| along the unit self-motion n (at most ``largest``), each followed by
        pseudoinverse corrections back to q's pose. Newton on h = 0 alone may stop on a
        maximum of w; this descends. Raises ValueError if it does not settle.
        """
        T = self.jacobian(q)[1]
        for _ in range(max_steps):
            h, dh = self._constraint(q)
            if abs(h) <= self.tol:
                return q
            n = null_vector(self.jacobian(q)[0])
            n /= np.linalg.norm(n)
            q = q + float(np.clip(-h / abs(dh @ n), -largest, largest)) * n
            for _ in range(self.max_iter):
                J, Tt = self.jacobian(q)
                e = pose_error(T, Tt)
                if max(np.linalg.norm(e[:3]), np.linalg.norm(e[3:])) <= self.tol:
                    break
                q = q + np.linalg.pinv(J) @ e
        raise ValueError(f'the self-motion did not reach a minimum of w in {max_steps} steps')

    def tangency(self, q: np.ndarray) -> float:
        """|n . dh/dq| / (|n| |dh/dq|) at q: 0 at the extended Jacobian's algorithmic
        singularity (the self-motion tangent to h = const).
        """
        n = null_vector(self.jacobian(q)[0])
        dh = self._constraint(q)[1]
        return float(abs(n @ dh) / (np.linalg.norm(n) * np.linalg.norm(dh)))

    # -----------------------------------------------------------------------------------------
    def solve(self, targets: np.ndarray, q_init: np.ndarray) -> BaselineResult:
        """Follow the poses from q_init (the first pose must be reached from q_init); the
        secondary task's origin (s_0, p_0) and the extended Jacobian's h_0 are taken at q_init.

        A singular step matrix (e.g. the extended Jacobian's algorithmic singularities) ends
        the run: ``failed_at`` names the point, ``q`` holds the points before it.
        """
        q = np.asarray(q_init, dtype=float).copy()
        if self.method == 'extended_jacobian_scaled':
            q = self.descend_self_motion(q)
        _, T0 = self.jacobian(q)
        s0, p0 = float(self.Js[0] @ q), T0[:3, 3].copy()
        self.h0 = float(q @ q)
        out = np.empty((len(targets), 7))
        its = np.zeros(len(targets), dtype=int)
        worst = 0.0
        t0 = time.perf_counter()
        extended = self.method in EXTENDED
        for i, T in enumerate(targets):
            s_goal = s0 + float(self.long @ (T[:3, 3] - p0))
            for it in range(self.max_iter):
                J, Tt = self.jacobian(q)
                e = pose_error(T, Tt)
                err = float(max(np.linalg.norm(e[:3]), np.linalg.norm(e[3:])))
                h, dh = self._constraint(q) if extended else (0.0, None)
                if max(err, abs(h)) <= self.tol:
                    break
                task = _Task(J, e, self.Js, np.array([s_goal - self.Js[0] @ q]), q, it == 0,
                             h, dh)
                try:
                    with np.errstate(all='raise'):
                        dq = self._step(task)
                    if not np.all(np.isfinite(dq)) or np.abs(dq).max() > 10.0:
                        raise FloatingPointError(f'joint step of {np.abs(dq).max():.3g}')
                except (np.linalg.LinAlgError, FloatingPointError) as exc:
                    why = f'singular step matrix ({exc})'
                    if extended and i > 0:
                        why += (f'; the self-motion is tangent to h = 0 at point {i - 1}: '
                                f'|cos(n, dh/dq)| = {self.tangency(out[i - 1]):.2g}')
                    return BaselineResult(out[:i], worst, its[:i], time.perf_counter() - t0,
                                          i, why)
                q = q + dq
            its[i] = it
            worst = max(worst, err)
            out[i] = q
        return BaselineResult(out, worst, its, time.perf_counter() - t0)
