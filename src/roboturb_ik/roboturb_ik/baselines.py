"""Classic redundancy resolution, for comparison on the same robot and path (seed 001, ch. 3).

* pseudoinverse with the null-space gradient term: qdot = J+ v + (I - J+ J) k_a (dw/dq)^T
  (eq. 3.25-3.26), w(q) the joint-range centring measure -1/2 sum((q - q_mid)/range)^2;
* damped least squares: qdot = J^T (J J^T + alpha^2 I)^-1 v (eq. 3.32; the seed prints
  J^T (J^T J + alpha^2 I)^-1, whose sizes do not match for a 6 x 7 J).

Both are closed-loop (the task-space error of the current pose is fed back) and iterate per
waypoint until the pose error is below ``tol``, so they follow the path as accurately as the
Davies solver; what differs is the joint-space solution (drift along the self-motion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .network import KinematicNetwork
from .roboturb import RoboturbIK
from .screws import cross


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix (small and moderate angles)."""
    c = max(-1.0, min(1.0, (np.trace(R) - 1) / 2))
    a = np.arccos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if a < 1e-9:
        return 0.5 * w
    return a / (2 * np.sin(a)) * w


@dataclass
class BaselineResult:
    q: np.ndarray
    max_pose_error: float
    iterations: np.ndarray


class ClassicIK:
    """Pseudoinverse (``method='pinv'``, gain ``ka``) or damped least squares (``'dls'``)."""

    def __init__(self, ik: RoboturbIK, method: str = 'pinv', ka: float = 0.0,
                 alpha: float = 0.01, tol: float = 1e-10, max_iter: int = 20) -> None:
        if method not in ('pinv', 'dls'):
            raise ValueError(f"method must be 'pinv' or 'dls', got {method!r}")
        self.ik, self.method, self.ka, self.alpha = ik, method, ka, alpha
        self.tol, self.max_iter = tol, max_iter
        m = ik.model
        self.net = KinematicNetwork(m.joints, m.root, np.zeros(7))
        lim = [m.limits[j.name] for j in m.joints]
        self.q_mid = np.array([(x.lower + x.upper) / 2 for x in lim])
        self.q_range = np.array([x.upper - x.lower for x in lim])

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

    def step(self, q: np.ndarray, T_goal: np.ndarray) -> tuple[np.ndarray, float]:
        J, Tt = self.jacobian(q)
        e = np.concatenate([rotation_vector(T_goal[:3, :3] @ Tt[:3, :3].T),
                            T_goal[:3, 3] - Tt[:3, 3]])
        if self.method == 'dls':
            dq = J.T @ np.linalg.solve(J @ J.T + self.alpha ** 2 * np.eye(6), e)
        else:
            Jp = np.linalg.pinv(J)
            dq = Jp @ e
            if self.ka:
                grad = -(q - self.q_mid) / self.q_range ** 2
                dq += (np.eye(7) - Jp @ J) @ (self.ka * grad)
        return q + dq, float(max(np.linalg.norm(e[:3]), np.linalg.norm(e[3:])))

    def solve(self, targets: np.ndarray, q_init: np.ndarray) -> BaselineResult:
        """Follow the poses from q_init (the first pose must be reached from q_init)."""
        q = np.asarray(q_init, dtype=float).copy()
        out = np.empty((len(targets), 7))
        its = np.zeros(len(targets), dtype=int)
        worst = 0.0
        for i, T in enumerate(targets):
            for k in range(self.max_iter):
                q_new, err = self.step(q, T)
                if err <= self.tol:
                    break
                q = q_new
            its[i] = k
            worst = max(worst, err)
            out[i] = q
        return BaselineResult(out, worst, its)
