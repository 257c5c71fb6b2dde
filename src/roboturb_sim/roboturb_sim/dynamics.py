"""Dynamics of serial arms with revolute and prismatic joints (seed 000, chapter 2).

* Lagrange-Euler (Uicker) formulation, the reference: tau = D(q) qdd + h(q, qd) + c(q) with
  D_ik = sum_j Tr(U_jk J_j U_ji^T) (eq. 2.26), h_ikm = sum_j Tr(U_jkm J_j U_ji^T) (eq. 2.28),
  c_i = -sum_j m_j g^T U_ji r_j (eq. 2.29); pseudo-inertia J_j (eq. 2.18). Plain numpy, O(n^4).
* Recursive Newton-Euler (inverse dynamics, the control laws' model) and the mass matrix from
  it, compiled (numba); forward dynamics qdd = D^-1 (tau - h - c) (the reference) and a
  classical RK4 step on the articulated-body algorithm (:mod:`roboturb_sim.articulated`, O(n),
  tested equal), for the 1 kHz loop.

An arm is data (:class:`ArmModel`): each joint's origin in its parent link (R, p at q = 0), axis,
type, and each link's mass, centre of mass and inertia (at the centre of mass, link frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
from numba import njit

from roboturb_description.bundles import made
from roboturb_description.inertia import G0, box_inertia, load_inertias
from roboturb_description.jit import inner, kernel
from roboturb_description.kernels import link_frames_into
from roboturb_description.model import roboturb_model as roboturb_kinematics
from roboturb_description.transforms import joint_motion, skew

from .articulated import aba
from .structs import ARM_FIELDS, Arm


@dataclass
class ArmModel:
    """Kinematic and inertial data of a serial arm of n joints (SI units).

    origin_R (n, 3, 3), origin_p (n, 3): joint frame in the parent link at q = 0; axis (n, 3)
    in the joint frame; prismatic (n,) bool; mass (n,); com (n, 3) and inertia (n, 3, 3) of the
    link each joint moves, in its frame; gravity (3,) in the base frame.
    """

    names: list[str]
    origin_R: np.ndarray
    origin_p: np.ndarray
    axis: np.ndarray
    prismatic: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    gravity: np.ndarray

    @property
    def n(self) -> int:
        return len(self.names)

    def scaled(self, mass_factors: np.ndarray) -> 'ArmModel':
        """The same arm with each link's mass and inertia scaled (a model error)."""
        f = np.asarray(mass_factors, dtype=float)
        return ArmModel(self.names, self.origin_R, self.origin_p, self.axis, self.prismatic,
                        self.mass * f, self.com, self.inertia * f[:, None, None], self.gravity)

    def arrays(self) -> Arm:
        """The model as the compiled functions take it (one reference: :class:`structs.Arm`,
        whose arrays Python reads as its attributes).
        """
        return made(_arm, ARM_FIELDS, (self.origin_R, self.origin_p, self.axis, self.prismatic,
                                       self.mass, self.com, self.inertia, self.gravity),
                    (float, float, float, np.int64, float, float, float, float))


@kernel
def _arm(oR, op, ax, prism, mass, com, inertia, g):
    return Arm(oR, op, ax, prism, mass, com, inertia, g)


def janus_model(g: float = G0) -> ArmModel:
    """The 2-link JANUS arm of seed 000, Table 5.1: a1 = 0.3 m, m1 = 3 kg, box 0.3 x 0.07 x
    0.07 m; a2 = 0.125 m, m2 = 1 kg, box 0.125 x 0.05 x 0.05 m; joints about z, the arm in the
    vertical xy plane with gravity along -y (so q = 0 is horizontal).
    """
    L = np.array([0.3, 0.125])
    H = np.array([0.07, 0.05])
    W = np.array([0.07, 0.05])
    m = np.array([3.0, 1.0])
    return ArmModel(
        names=['joint_1', 'joint_2'], origin_R=np.repeat(np.eye(3)[None], 2, axis=0),
        origin_p=np.array([[0.0, 0, 0], [L[0], 0, 0]]),
        axis=np.array([[0, 0, 1.0], [0, 0, 1.0]]), prismatic=np.array([False, False]),
        mass=m, com=np.column_stack([L / 2, np.zeros(2), np.zeros(2)]),
        inertia=np.array([box_inertia(m[k], L[k], H[k], W[k]) for k in range(2)]),
        gravity=np.array([0.0, -g, 0.0]))


def roboturb_dynamics(path: Optional[Path] = None) -> ArmModel:
    """The Roboturb: geometry from roboturb_description's kinematic model, masses and inertias
    from its ``roboturb_dynamics.yaml`` (estimates), or from ``path``.
    """
    kin = roboturb_kinematics()
    links, g = load_inertias(path)
    missing = [j.child for j in kin.joints if j.child not in links]
    if missing:
        raise ValueError(f'no inertial data for links {missing}')
    inert = [links[j.child] for j in kin.joints]
    return ArmModel(names=[j.name for j in kin.joints],
                    origin_R=np.array([j.origin[:3, :3] for j in kin.joints]),
                    origin_p=np.array([j.origin[:3, 3] for j in kin.joints]),
                    axis=np.array([j.axis for j in kin.joints]),
                    prismatic=np.array([j.kind == 'P' for j in kin.joints]),
                    mass=np.array([x.mass for x in inert]), com=np.array([x.com for x in inert]),
                    inertia=np.array([x.inertia for x in inert]),
                    gravity=np.array([0.0, 0.0, -g]))


# ---------------------------------------------------------------------------------------------
# Lagrange-Euler (the reference)

def _joint_T(model: ArmModel, k: int, q: float) -> np.ndarray:
    """T_parent_link (4, 4) of joint k at q: its origin, then its motion."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = model.origin_R[k], model.origin_p[k]
    return T @ joint_motion(model.axis[k], bool(model.prismatic[k]), q)


def _Q(model: ArmModel, k: int) -> np.ndarray:
    """Derivative operator of joint k in its own frame: dA/dq = A_origin Q_k E (eq. 2.7)."""
    Q = np.zeros((4, 4))
    a = model.axis[k]
    if model.prismatic[k]:
        Q[:3, 3] = a
    else:
        Q[:3, :3] = skew(a)
    return Q


def pseudo_inertia(model: ArmModel, k: int) -> np.ndarray:
    """J_k (eq. 2.18) from the inertia at the centre of mass, in the link frame."""
    m, r = model.mass[k], model.com[k]
    I_o = model.inertia[k] + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    J = np.zeros((4, 4))
    J[:3, :3] = 0.5 * np.trace(I_o) * np.eye(3) - I_o
    J[:3, 3] = J[3, :3] = m * r
    J[3, 3] = m
    return J


def lagrange_euler(model: ArmModel, q: np.ndarray, qd: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(D (n, n), h (n,), c (n,)) of tau = D qdd + h + c (seed 000, eq. 2.23-2.29).

    With A_k = O_k E_k(q_k) (O_k the fixed origin, E_k = exp(Q_k q_k)): dA_k/dq_k = O_k Q_k E_k
    and d2A_k/dq_k^2 = O_k Q_k Q_k E_k; U_jk = d(0A_j)/dq_k (eq. 2.7), U_jkm (eq. 2.27).
    """
    n = model.n
    O, E, Q = [], [], []
    for k in range(n):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = model.origin_R[k], model.origin_p[k]
        O.append(T)
        E.append(np.linalg.solve(T, _joint_T(model, k, q[k])))
        Q.append(_Q(model, k))

    def chain(j: int, orders: dict) -> np.ndarray:
        """0A_j with joint k differentiated orders[k] times (0-based k, j links)."""
        M = np.eye(4)
        for k in range(j):
            d = orders.get(k, 0)
            M = M @ O[k] @ np.linalg.matrix_power(Q[k], d) @ E[k] if d else M @ O[k] @ E[k]
        return M

    J = [pseudo_inertia(model, k) for k in range(n)]
    U = {(j, k): chain(j + 1, {k: 1}) for j in range(n) for k in range(j + 1)}
    D = np.zeros((n, n))
    for i in range(n):
        for k in range(n):
            D[i, k] = sum(np.trace(U[(j, k)] @ J[j] @ U[(j, i)].T)
                          for j in range(max(i, k), n))
    h = np.zeros(n)
    for i in range(n):
        for k in range(n):
            for m in range(n):
                orders = {k: 2} if k == m else {k: 1, m: 1}
                hikm = sum(np.trace(chain(j + 1, orders) @ J[j] @ U[(j, i)].T)
                           for j in range(max(i, k, m), n))
                h[i] += hikm * qd[k] * qd[m]
    g4 = np.concatenate([model.gravity, [0.0]])
    c = np.array([-sum(model.mass[j] * g4 @ U[(j, i)] @ np.append(model.com[j], 1.0)
                       for j in range(i, n)) for i in range(n)])
    return D, h, c


def energy(model: ArmModel, q: np.ndarray, qd: np.ndarray) -> float:
    """Kinetic plus potential energy (J): 1/2 qd^T D qd - sum m_k g . r_com,k."""
    D = mass_matrix(model, q)
    T = np.eye(4)
    V = 0.0
    for k in range(model.n):
        T = T @ _joint_T(model, k, q[k])
        V -= model.mass[k] * model.gravity @ (T[:3, :3] @ model.com[k] + T[:3, 3])
    return float(0.5 * qd @ D @ qd + V)


# ---------------------------------------------------------------------------------------------
# Recursive Newton-Euler and friends (compiled)

@njit(cache=True, inline='always')
def _mv(M, v, out):
    for i in range(3):
        out[i] = M[i, 0] * v[0] + M[i, 1] * v[1] + M[i, 2] * v[2]


@njit(cache=True, inline='always')
def _cx(a, b, out):
    x = a[1] * b[2] - a[2] * b[1]
    y = a[2] * b[0] - a[0] * b[2]
    z = a[0] * b[1] - a[1] * b[0]
    out[0], out[1], out[2] = x, y, z


@inner
def _rnea_kin(R, p, arm, qd, qdd, g, W, tau):
    """Newton-Euler on precomputed link poses, gravity g; W: (n, 6, 3) scratch; tau written."""
    ax, prism, mass, com, inertia = arm.ax, arm.prism, arm.mass, arm.com, arm.inertia
    n = qd.shape[0]
    w = np.zeros(3)
    dw = np.zeros(3)
    a = np.empty(3)
    for i in range(3):
        a[i] = -g[i]
    t1 = np.empty(3)
    t2 = np.empty(3)
    zk = np.empty(3)
    ck = np.empty(3)
    ac = np.empty(3)
    Iw_w = np.empty(3)
    Iw_dw = np.empty(3)
    r = np.empty(3)
    for k in range(n):
        _mv(R[k], ax[k], zk)
        for i in range(3):
            W[k, 0, i] = zk[i]
            r[i] = p[k, i] - (p[k - 1, i] if k > 0 else 0.0)
        _cx(dw, r, t1)
        _cx(w, r, t2)
        _cx(w, t2, t2)
        for i in range(3):
            a[i] += t1[i] + t2[i]
        if prism[k] == 1:
            _cx(w, zk, t1)
            for i in range(3):
                a[i] += 2.0 * qd[k] * t1[i] + zk[i] * qdd[k]
        else:
            _cx(w, zk, t1)
            for i in range(3):
                dw[i] += zk[i] * qdd[k] + qd[k] * t1[i]
                w[i] += zk[i] * qd[k]
        _mv(R[k], com[k], ck)
        for i in range(3):
            W[k, 1, i] = ck[i]
        _cx(dw, ck, t1)
        _cx(w, ck, t2)
        _cx(w, t2, t2)
        for i in range(3):
            ac[i] = a[i] + t1[i] + t2[i]
        # inertia in the base frame applied to w and dw: R I R^T v
        _mv_t(R[k], w, t1)
        _mv(inertia[k], t1, t2)
        _mv(R[k], t2, Iw_w)
        _mv_t(R[k], dw, t1)
        _mv(inertia[k], t1, t2)
        _mv(R[k], t2, Iw_dw)
        _cx(w, Iw_w, t1)
        for i in range(3):
            W[k, 2, i] = mass[k] * ac[i]          # F
            W[k, 3, i] = Iw_dw[i] + t1[i]         # N
    f = np.zeros(3)
    nn = np.zeros(3)
    F = np.empty(3)
    for k in range(n - 1, -1, -1):
        for i in range(3):
            F[i] = W[k, 2, i]
            ck[i] = W[k, 1, i]
        _cx(ck, F, t1)
        if k < n - 1:
            for i in range(3):
                r[i] = p[k + 1, i] - p[k, i]
            _cx(r, f, t2)
            for i in range(3):
                nn[i] = W[k, 3, i] + nn[i] + t1[i] + t2[i]
        else:
            for i in range(3):
                nn[i] = W[k, 3, i] + t1[i]
        for i in range(3):
            f[i] = F[i] + f[i]
        if prism[k] == 1:
            tau[k] = W[k, 0, 0] * f[0] + W[k, 0, 1] * f[1] + W[k, 0, 2] * f[2]
        else:
            tau[k] = W[k, 0, 0] * nn[0] + W[k, 0, 1] * nn[1] + W[k, 0, 2] * nn[2]


@njit(cache=True, inline='always')
def _mv_t(M, v, out):
    for i in range(3):
        out[i] = M[0, i] * v[0] + M[1, i] * v[1] + M[2, i] * v[2]


@kernel
def rnea(arm, q, qd, qdd):
    """Inverse dynamics tau = D qdd + h + c (recursive Newton-Euler) of ``arm`` (structs.Arm)."""
    oR, op, ax, prism, g = arm.oR, arm.op, arm.ax, arm.prism, arm.g
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    W = np.empty((n, 4, 3))
    tau = np.empty(n)
    link_frames_into(oR, op, ax, prism, q, R, p)
    _rnea_kin(R, p, arm, qd, qdd, g, W, tau)
    return tau


@kernel
def mass_and_bias(arm, q, qd):
    """(D (n, n), h + c (n,)): D column by column from Newton-Euler with qd = 0, g = 0."""
    oR, op, ax, prism, g = arm.oR, arm.op, arm.ax, arm.prism, arm.g
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    p = np.empty((n, 3))
    W = np.empty((n, 4, 3))
    link_frames_into(oR, op, ax, prism, q, R, p)
    zero = np.zeros(n)
    g0 = np.zeros(3)
    D = np.empty((n, n))
    col = np.empty(n)
    e = np.zeros(n)
    for k in range(n):
        e[:] = 0.0
        e[k] = 1.0
        _rnea_kin(R, p, arm, zero, e, g0, W, col)
        for r in range(n):
            D[r, k] = col[r]
    bias = np.empty(n)
    _rnea_kin(R, p, arm, qd, zero, g, W, bias)
    return D, bias


@kernel
def forward_dynamics(arm, q, qd, tau):
    """Qdd = D^-1 (tau - h - c) (seed 000, eq. 3.13), by solving D qdd = tau - bias."""
    D, bias = mass_and_bias(arm, q, qd)
    return np.linalg.solve(D, tau - bias)


def rk4_of(accel):
    """The one RK4 of the simulation, compiled for an acceleration function: ``accel(ctx, t, q,
    qd)`` returns q'' (n,) and what it measured on the way (the contact force, or 0.0). Returns
    the step ``(ctx, t, q, qd, dt) -> (q, qd after dt, what accel measured at the step's
    start)``, one classical Runge-Kutta 4 step of q'' = a(t, q, q') from time t.

    A factory, not a function taking ``accel``: a compiled function that passes another one
    as a value cannot be cached by numba; a closure over it can (its cache key hashes it). The
    step is ``inner``: only compiled code calls it.
    """
    @inner
    def rk4(ctx, t, q, qd, dt):
        h = 0.5 * dt
        a1, measured = accel(ctx, t, q, qd)
        q2, v2 = q + h * qd, qd + h * a1
        a2, _ = accel(ctx, t + h, q2, v2)
        q3, v3 = q + h * v2, qd + h * a2
        a3, _ = accel(ctx, t + h, q3, v3)
        q4, v4 = q + dt * v3, qd + dt * a3
        a4, _ = accel(ctx, t + dt, q4, v4)
        return (q + dt / 6.0 * (qd + 2 * v2 + 2 * v3 + v4),
                qd + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4), measured)
    return rk4


@inner
def held_torque(ctx, t, q, qd):
    """The arm's acceleration under a torque held over the step (ctx = (arm, tau)), by the
    articulated-body algorithm (equal to D^-1 (tau - h - c)): an ``accel`` of :func:`rk4_of`.
    """
    arm, tau = ctx
    return aba(arm, q, qd, tau), 0.0


_rk4_held = rk4_of(held_torque)


@kernel
def rk4_step(arm, q, qd, tau, dt):
    """One RK4 step of the arm under a torque held over the step: (q, qd) after dt."""
    qn, vn, _ = _rk4_held((arm, tau), 0.0, q, qd, dt)
    return qn, vn


def inverse_dynamics(model: ArmModel, q, qd, qdd) -> np.ndarray:
    return rnea(model.arrays(), np.asarray(q, float), np.asarray(qd, float),
                np.asarray(qdd, float))


def mass_matrix(model: ArmModel, q) -> np.ndarray:
    a = model.arrays()
    return mass_and_bias(a, np.asarray(q, float), np.zeros(model.n))[0]


def simulate_free(model: ArmModel, q0, qd0, duration: float, dt: float):
    """Unforced motion (tau = 0) by RK4: times, q (N, n), qd (N, n)."""
    a = model.arrays()
    steps = int(round(duration / dt))
    q, qd = np.asarray(q0, float).copy(), np.asarray(qd0, float).copy()
    Q, QD = np.empty((steps + 1, model.n)), np.empty((steps + 1, model.n))
    Q[0], QD[0] = q, qd
    tau = np.zeros(model.n)
    for k in range(steps):
        q, qd = rk4_step(a, q, qd, tau, dt)
        Q[k + 1], QD[k + 1] = q, qd
    return np.arange(steps + 1) * dt, Q, QD
