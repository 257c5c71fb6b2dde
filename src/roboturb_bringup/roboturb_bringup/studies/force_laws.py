"""Force-control laws of seed 002, one function per law, each citing its equation.

Impedance (§2): 1-DOF plant m_a x'' + d_a x' + k_a x = f_u + F (eq. 1) and target impedance
m_d x'' + d_d (x' - x_d') + k_d (x - x_d) = F (eq. 2): laws 3a, 3b, 4; multi-DOF active impedance
in operational space (eq. 7-18), its M_y = M(q) form (eq. 19-20), low-speed and gravity forms
(eq. 21-22) and stiffness (compliance) control (eq. 23). Hybrid (§3): feedback compensation with
selection matrices in the contact frame (eq. 24-29); dynamic hybrid control (eq. 30-61) with the
null-space term of redundant arms, and its simplified form (eq. 62).

Arm laws take the model's terms as arrays: H (n, n), c_N = h + g (n,), J (6, n) with task
velocities (v; omega), Jdqd = J' qd (6,); n may exceed 6 (the Roboturb), then J^-1 is the right
pseudoinverse J^+ = J^T (J J^T)^-1 (J J^+ = I keeps every task-space identity) and a rank below 6
raises :class:`SingularTask` instead of dividing by it.

Corrections to the seed's prints, each also said where it is used:
* eq. 16: M_y = J^-T H J^-1 (printed J^-T H J^-T); eq. 17: c_Ny = J^-T c_N - M_y J' qd
  (printed J^T c_N);
* eq. 18 as printed holds for y_d'' = 0; here the desired acceleration enters: closed loop
  M_d y_e'' + D_d y_e' + K_d y_e = F;
* eq. 52a-55: the constraint rows are E_f (printed E_p): E_f J_r qdd = b_2 = -E_f J_r' qd -
  E_f' r', K = (E_f J_r H^-1 J_r^T E_f^T)^-1;
* eq. 58: E^-1 (printed J^-1);
* eq. 62: + J_r^T E_f^T u_2, the sign of eq. 59 (printed -), so that f_F = u_2 as in eq. 60b.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class SingularTask(ValueError):
    """The task Jacobian (or a constraint matrix) has lost rank: no force/impedance law."""


# --- 1 DOF (§2.2) ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Impedance1:
    """m, d, k of a 1-DOF mass-spring-damper (plant: eq. 1; target: eq. 2)."""

    m: float
    d: float
    k: float

    @property
    def natural_frequency(self) -> float:
        """omega_c = sqrt(k / m) (eq. 5), rad/s."""
        return float(np.sqrt(self.k / self.m))

    @property
    def damping_ratio(self) -> float:
        """Zeta = d / (2 sqrt(m k)) (eq. 6)."""
        return float(self.d / (2.0 * np.sqrt(self.m * self.k)))

    @classmethod
    def from_zeta(cls, m: float, k: float, zeta: float) -> 'Impedance1':
        return cls(m, 2.0 * zeta * np.sqrt(m * k), k)


def law_3a(plant: Impedance1, target: Impedance1, x: float, xd: float, xdd: float,
           x_ref: float, xd_ref: float) -> float:
    """f_u with x, x', x'' measured (eq. 3a)."""
    a, t = plant, target
    return ((a.m - t.m) * xdd + (a.d - t.d) * xd + (a.k - t.k) * x + t.d * xd_ref
            + t.k * x_ref)


def law_3b(plant: Impedance1, target: Impedance1, x: float, xd: float, F: float,
           x_ref: float, xd_ref: float) -> float:
    """f_u with x, x' and the external force F measured (eq. 3b)."""
    a, t = plant, target
    r = a.m / t.m
    return ((a.d - r * t.d) * xd + (a.k - r * t.k) * x - (1.0 - r) * F
            + r * (t.d * xd_ref + t.k * x_ref))


def law_4(plant: Impedance1, target: Impedance1, x: float, xd: float, x_ref: float,
          xd_ref: float) -> float:
    """f_u when the target keeps the plant's mass, m_d = m_a (eq. 4): position and velocity
    feedback only.
    """
    a, t = plant, target
    return (a.d - t.d) * xd + (a.k - t.k) * x + t.d * xd_ref + t.k * x_ref


def plant_acceleration(plant: Impedance1, x: float, xd: float, f_u: float, F: float) -> float:
    """X'' of eq. 1."""
    return (f_u + F - plant.d * xd - plant.k * x) / plant.m


# --- operational space (§2.3) ------------------------------------------------------------------

def right_inverse(J: np.ndarray, min_sigma: float = 1e-9) -> np.ndarray:
    """J^-1 for a square J, J^+ = J^T (J J^T)^-1 for a wide one; SingularTask when the
    smallest singular value is below ``min_sigma`` (relative to the largest).
    """
    s = np.linalg.svd(J, compute_uv=False)
    rank = int(np.sum(s > min_sigma * s[0]))
    if rank < J.shape[0]:
        raise SingularTask(f'task Jacobian has rank {rank} < {J.shape[0]} (singular values '
                           f'{np.array2string(s, precision=3)})')
    return np.linalg.solve(J @ J.T, J).T if J.shape[1] > J.shape[0] else np.linalg.inv(J)


def task_inertia(H: np.ndarray, J: np.ndarray) -> np.ndarray:
    """M_y = J^-T H J^-1 (eq. 16, corrected: the seed prints J^-T H J^-T)."""
    Ji = right_inverse(J)
    return Ji.T @ H @ Ji


def impedance_torque(H, c_N, J, Jdqd, F, y_e, yd_e, ydd_d, target, null=None):
    """Active impedance in operational space (eq. 18): tau such that the closed loop is
    M_d y_e'' + D_d y_e' + K_d y_e = F (eq. 7), for the plant H qdd + c_N = tau + J^T F (eq. 14).

    tau = c_N + H J^-1 (y_d'' - J' qd - M_d^-1 (D_d y_e' + K_d y_e - F)) - J^T F, which is the
    seed's eq. 18 with y_d'' = 0; target = (M_d, D_d, K_d), the target impedance (6, 6) each;
    ``null`` (n,) is a joint acceleration projected on J's null space (redundant arms).
    """
    M_d, D_d, K_d = target
    Ji = right_inverse(J)
    a_task = ydd_d - Jdqd - np.linalg.solve(M_d, D_d @ yd_e + K_d @ y_e - F)
    qdd = Ji @ a_task
    if null is not None:
        qdd = qdd + (np.eye(J.shape[1]) - Ji @ J) @ null
    return c_N + H @ qdd - J.T @ F


def impedance_torque_natural_inertia(c_N, H, J, Jdqd, F, y_e, yd_e, D_d, K_d, K_Fd):
    """Eq. 20: the target keeps the arm's task inertia, M_y(q) y'' + D_d y_e' + K_d y_e =
    K_Fd F (eq. 19; y_d'' = 0 as in the seed).
    """
    Ji = right_inverse(J)
    return c_N - H @ (Ji @ Jdqd) - J.T @ (D_d @ yd_e + K_d @ y_e - (K_Fd - np.eye(6)) @ F)


def impedance_torque_low_speed(g, J, F, y_e, yd_e, D_d, K_d, K_Fd):
    """Eq. 22 (eq. 21 with the gravity torque g added): velocity terms neglected."""
    return g - J.T @ (D_d @ yd_e + K_d @ y_e - (K_Fd - np.eye(6)) @ F)


def stiffness_torque(g, J, K_d, q_e):
    """Stiffness (compliance) control, eq. 23 plus gravity: tau = g - J^T K_d J q_e, q_e = q -
    q_d; the static stiffness in task space is K_d.
    """
    return g - J.T @ (K_d @ (J @ q_e))


# --- hybrid control by feedback compensation (§3.1) --------------------------------------------

@dataclass
class HybridFeedback:
    """Eq. 24-29 in a contact frame (rows of R_c: tangents then the normal, in the base frame):
    S_p selects position-controlled directions, S_f = I - S_p force-controlled ones; PD in joint
    space on q_e = J^-1 y_e (eq. 26-27), integral force law (eq. 28).

    ``integrate='joint'`` is eq. 28 as printed: tau_f = K_fi int J^T f_e dt, K_fi (n, n). While
    the posture changes (sliding along the surface) the joint-space integral no longer maps to a
    purely normal tool force, and the position loop must hold the tangential remainder: a
    steady tangential error (measured 2.3 mm on the JANUS test). ``integrate='task'`` integrates
    the force error in the task space and maps it by the current J: tau_f = J^T K_fi int f_e dt,
    K_fi (k, k); the same law at a fixed posture, and the force command stays normal.
    """

    R_c: np.ndarray          # (k, k) base -> contact frame (k = task dimension)
    S_p: np.ndarray          # (k, k) diagonal selection of position directions (eq. 24)
    K_pp: np.ndarray         # (n, n)
    K_vp: np.ndarray         # (n, n)
    K_fi: np.ndarray         # (n, n) for 'joint', (k, k) for 'task'
    integrate: str = 'task'
    integral: np.ndarray = None   # int tau_e dt (n,) or int f_e dt (k,)

    def __post_init__(self) -> None:
        if self.integrate not in ('joint', 'task'):
            raise ValueError(f"integrate must be 'joint' or 'task', got {self.integrate!r}")
        if self.integral is None:
            self.integral = np.zeros(self.K_fi.shape[0])

    @property
    def S_f(self) -> np.ndarray:
        return np.eye(len(self.S_p)) - self.S_p

    def torque(self, J, y, yd, y_ref, yd_ref, f, f_ref, dt: float) -> np.ndarray:
        """Tau = tau_p + tau_f (eq. 29) for task position y, velocity yd and measured force f
        (base frame, the force the tool exerts on the surface); advances the integral by dt.
        """
        Rc = self.R_c
        y_e = Rc.T @ (self.S_p @ (Rc @ (y_ref - y)))             # eq. 24, back in the base
        yd_e = Rc.T @ (self.S_p @ (Rc @ (yd_ref - yd)))
        f_e = Rc.T @ (self.S_f @ (Rc @ (f_ref - f)))             # eq. 25
        Ji = right_inverse(J)
        q_e, qd_e = Ji @ y_e, Ji @ yd_e                            # eq. 26a, 26b
        tau_p = self.K_pp @ q_e + self.K_vp @ qd_e                 # eq. 27
        if self.integrate == 'joint':
            self.integral = self.integral + (J.T @ f_e) * dt       # eq. 26c, 28
            tau_f = self.K_fi @ self.integral
        else:
            self.integral = self.integral + f_e * dt
            tau_f = J.T @ (self.K_fi @ self.integral)
        return tau_p + tau_f                                       # eq. 29


# --- dynamic hybrid control (§3.2) -------------------------------------------------------------

def constrained_dynamics(H, c_N, J_r, Jdqd, E_f, Edot_f_rdot, tau_c):
    """Joint accelerations and constraint force f_F (m,) of the arm pressed on the constraint
    surfaces E_f r' = 0 under the command tau_c (eq. 51-55, E_f corrected for E_p):
    H qdd + (E_f J_r)^T f_F = b_1 = tau_c - c_N; E_f J_r qdd = b_2 = -E_f J_r' qd - E_f' r'.
    """
    A = E_f @ J_r
    b1 = tau_c - c_N
    b2 = -E_f @ Jdqd - Edot_f_rdot
    Hi_b1 = np.linalg.solve(H, b1)
    HiAt = np.linalg.solve(H, A.T)
    S = A @ HiAt
    if np.linalg.matrix_rank(S) < S.shape[0]:
        raise SingularTask('the constraint rows E_f J_r have lost rank')
    K = np.linalg.inv(S)                                       # eq. 55
    f_F = -K @ (b2 - A @ Hi_b1)                                # eq. 54
    qdd = Hi_b1 - HiAt @ f_F                                   # eq. 53
    return qdd, f_F


def dynamic_hybrid_torque(H, c_N, J_r, Jdqd, E, Edot_rdot, m: int, u1, u2, k=None):
    """Eq. 56-59: tau_c = H qdd_d + c_N + J_r^T E_f^T u_2 with
    qdd_d = J_r^+ (E^-1 ([u_1; 0] - E' r') - J_r' qd) + (I - J_r^+ J_r) k (eq. 58, E^-1 for the
    printed J^-1). E (6, 6) stacks E_p (6 - m rows) over E_f (m rows); Edot_rdot = E' r' (6,).
    Closed loop (eq. 60): y_p'' = u_1 and f_F = u_2; k (n,) moves only the null space.
    """
    Ji = right_inverse(J_r)
    if np.linalg.matrix_rank(E) < 6:
        raise SingularTask('the constraint frame E is singular')
    rhs = np.concatenate([np.asarray(u1, float), np.zeros(m)]) - Edot_rdot
    qdd_d = Ji @ (np.linalg.solve(E, rhs) - Jdqd)
    if k is not None:
        qdd_d = qdd_d + (np.eye(J_r.shape[1]) - Ji @ J_r) @ k
    E_f = E[6 - m:]
    return H @ qdd_d + c_N + J_r.T @ (E_f.T @ np.asarray(u2, float))


def dynamic_hybrid_torque_simplified(H, J_r, E, m: int, u1, u2):
    """Eq. 62, the low-speed form (c_N, E' J_r qd and J_r' qd neglected; + sign of eq. 59)."""
    Ji = right_inverse(J_r)
    rhs = np.concatenate([np.asarray(u1, float), np.zeros(m)])
    return H @ (Ji @ np.linalg.solve(E, rhs)) + J_r.T @ (E[6 - m:].T @ np.asarray(u2, float))
