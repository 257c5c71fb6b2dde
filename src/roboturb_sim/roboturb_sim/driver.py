"""The simulated joint driver: the PXI controller's stand-in (seed 000, chapter 3).

A trajectory (times, positions, optionally velocities and accelerations) is interpolated as
joint_trajectory_controller does (quintic with positions, velocities and accelerations, cubic
with positions and velocities, linear with positions), from the current state to the first
point; the arm follows it under linearizing control u = D*(q)(qdd_r + Kd de + Kp e) + h* + c*
(eq. 3.16-3.20; the controller's model * may differ from the plant) or a plain PD with gravity
compensation; the plant integrates qdd = D^-1 (u - h - c) by RK4 at the control rate. Encoders
quantize the measured positions. Position, velocity and effort limits and a path tolerance stop
the arm (it holds its position) with a fault.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Optional, Sequence

import numpy as np
from numba import njit

from roboturb_description import encoders
from roboturb_description.kernels import quantize
from roboturb_msgs_py.params import param

from .articulated import aba
from .contact_loop import HYBRID, IMPEDANCE, POSITION, run_contact_steps
from .loop_status import DONE, FAULT_TEXT, RUNNING, command_status, commit_state
from .reference import reference_at
from .surfaces import HeightField, blade_field, plane_field
from .dynamics import (
    ArmModel,
    mass_matrix,
    rk4_combine,
    rk4_stage,
    rk4_step,
    rnea,
)

IDLE, EXECUTING, HOLDING, FAULT = 'idle', 'executing', 'holding', 'fault'
# status codes of the compiled loop
# control laws (seed 000): eq. 3.17, the PD inside D (error dynamics e'' + Kd e' + Kp e = 0);
# eq. 3.20, computed torque tau = D qdd_r + h + c plus a joint PD outside D (D e'' + Kd e' +
# Kp e = 0: gains in N m/rad); PD with gravity compensation
EQ_3_17, EQ_3_20, PD = 0, 2, 1
CONTROLLERS = {'eq_3_17': EQ_3_17, 'linearizing': EQ_3_17, 'eq_3_20': EQ_3_20, 'pd': PD}


class TrajectoryRejected(ValueError):
    """A trajectory the driver refuses; the message gives the reason."""


@dataclass
class Limits:
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray


def segment_coefficients(t0, q0, v0, a0, t1, q1, v1, a1, order: int) -> np.ndarray:
    """Polynomial coefficients (..., 6, n), ascending powers of (t - t0), of segments: quintic
    (order 5) matching q, v, a at both ends, cubic (3) matching q, v, linear (1).

    q0 ... a1 are (n,) for one segment, giving (6, n), or (S, n) for S segments (t0, t1 then
    (S, 1)), giving (S, 6, n).
    """
    T = np.asarray(t1, float) - np.asarray(t0, float)
    q0, v0, a0, q1, v1, a1 = (np.asarray(x, float) for x in (q0, v0, a0, q1, v1, a1))
    shape = np.broadcast_shapes(q0.shape, np.shape(T))
    c = np.zeros(shape[:-1] + (6,) + shape[-1:])
    if order == 1:
        c[..., 0, :], c[..., 1, :] = q0, (q1 - q0) / T
    elif order == 3:
        c[..., 0, :], c[..., 1, :] = q0, v0
        c[..., 2, :] = (3 * (q1 - q0) - (2 * v0 + v1) * T) / T ** 2
        c[..., 3, :] = (2 * (q0 - q1) + (v0 + v1) * T) / T ** 3
    else:
        c[..., 0, :], c[..., 1, :], c[..., 2, :] = q0, v0, a0 / 2
        h = q1 - q0
        c[..., 3, :] = (20 * h - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T ** 2) / (2 * T ** 3)
        c[..., 4, :] = (-30 * h + (14 * v1 + 16 * v0) * T
                        + (3 * a0 - 2 * a1) * T ** 2) / (2 * T ** 4)
        c[..., 5, :] = (12 * h - 6 * (v1 + v0) * T - (a0 - a1) * T ** 2) / (2 * T ** 5)
    return c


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
        coeffs[1:] = segment_coefficients(t[:-1, None], q[:-1], V[:-1], A[:-1], t[1:, None],
                                          q[1:], V[1:], A[1:], order)
    return Prepared(np.concatenate([[np.nan], t]), coeffs, q, V, A, order)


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


@njit(cache=True)
def _control(t, q, qd, times, coeffs, final, ctrl, mode, kp, kd, M0, counts, qr, vr, ar, qm):
    """Control torque at time t for state (q, qd) (measured through the encoders)."""
    n = q.shape[0]
    done = reference_at(times, coeffs, final, t, qr, vr, ar)
    v = np.empty(n)
    for j in range(n):
        qm[j] = quantize(q[j], counts[j])
        v[j] = ar[j] + kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
    if mode == EQ_3_17:
        u = rnea(ctrl[0], ctrl[1], ctrl[2], ctrl[3], ctrl[4], ctrl[5], ctrl[6], ctrl[7],
                 qm, qd, v)
    elif mode == EQ_3_20:
        u = rnea(ctrl[0], ctrl[1], ctrl[2], ctrl[3], ctrl[4], ctrl[5], ctrl[6], ctrl[7],
                 qm, qd, ar)                          # tau(q), eq. 3.19
        for j in range(n):
            u[j] += kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
    else:
        zero = np.zeros(n)
        u = rnea(ctrl[0], ctrl[1], ctrl[2], ctrl[3], ctrl[4], ctrl[5], ctrl[6], ctrl[7],
                 qm, zero, zero)                      # gravity compensation
        for j in range(n):
            u[j] += M0[j] * (kp[j] * (qr[j] - qm[j]) + kd[j] * (vr[j] - qd[j]))
    return u, done


@njit(cache=True)
def _rk4_continuous(dt, t, q, qd, u, times, coeffs, final, P, ctrl, mode, kp, kd, M0, counts,
                    qr, vr, ar, qm):
    """One RK4 step with the control law evaluated in every stage (an ideal continuous-time
    controller); u is the torque at the step's start.
    """
    a1 = aba(P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], q, qd, u)
    q2, v2 = rk4_stage(q, qd, qd, a1, 0.5 * dt)
    u2, _ = _control(t + 0.5 * dt, q2, v2, times, coeffs, final, ctrl, mode, kp, kd, M0,
                     counts, qr, vr, ar, qm)
    a2 = aba(P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], q2, v2, u2)
    q3, v3 = rk4_stage(q, qd, v2, a2, 0.5 * dt)
    u3, _ = _control(t + 0.5 * dt, q3, v3, times, coeffs, final, ctrl, mode, kp, kd, M0,
                     counts, qr, vr, ar, qm)
    a3 = aba(P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], q3, v3, u3)
    q4, v4 = rk4_stage(q, qd, v3, a3, dt)
    u4, _ = _control(t + dt, q4, v4, times, coeffs, final, ctrl, mode, kp, kd, M0, counts,
                     qr, vr, ar, qm)
    a4 = aba(P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], q4, v4, u4)
    return rk4_combine(q, qd, dt, qd, v2, v3, v4, a1, a2, a3, a4)


@njit(cache=True)
def run_steps(steps, dt, t, q, qd, times, coeffs, final, plant, ctrl, mode, kp, kd, M0,
              lower, upper, vmax, emax, tol, counts, out_u, out_err, continuous):
    """Advance ``steps`` control steps from simulated time t (state q, qd changed in place).

    The digital controller (continuous = False) holds its torque over each step (zero-order
    hold) while RK4 integrates the plant; continuous = True evaluates the control law in every
    RK4 stage (an ideal continuous-time controller, for validation against the analytic error
    dynamics). Returns (status, steps done, time); out_u: last torques; out_err: max |e|.
    """
    n = q.shape[0]
    qr = np.empty(n)
    vr = np.empty(n)
    ar = np.empty(n)
    qm = np.empty(n)
    reached = False
    P = plant
    for s in range(steps):
        u, done = _control(t, q, qd, times, coeffs, final, ctrl, mode, kp, kd, M0, counts,
                           qr, vr, ar, qm)
        status = command_status(qr, qm, u, tol, emax, out_err, out_u)
        if status != RUNNING:
            return status, s, t
        if continuous:
            qn, vn = _rk4_continuous(dt, t, q, qd, u, times, coeffs, final, plant, ctrl, mode,
                                     kp, kd, M0, counts, qr, vr, ar, qm)
        else:
            qn, vn = rk4_step(P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], q, qd, u, dt)
        t += dt
        status = commit_state(q, qd, qn, vn, lower, upper, vmax)
        if status != RUNNING:
            return status, s + 1, t
        if done:
            reached = True
    return (DONE if reached else RUNNING), steps, t


def _check_controller(v) -> Optional[str]:
    return None if v in CONTROLLERS else f'must be one of {sorted(CONTROLLERS)}'


CONTROL_MODES = {'position': POSITION, 'hybrid': HYBRID, 'impedance': IMPEDANCE}
SURFACE_SHAPES = ('plane', 'blade')


def _check_mode(v) -> Optional[str]:
    return None if v in CONTROL_MODES else f'must be one of {list(CONTROL_MODES)}'


def _check_shape(v) -> Optional[str]:
    return None if v in SURFACE_SHAPES else f'must be one of {list(SURFACE_SHAPES)}'


def check_driver_settings(s: 'DriverSettings') -> Optional[str]:
    """The reason a combination of settings is refused, or None."""
    if s.control_mode != 'position' and not s.surface:
        return (f'control_mode {s.control_mode} needs surface:=true (the contact surface it '
                'acts on)')
    if s.surface and np.linalg.norm(s.surface_normal) < 1e-9:
        return 'surface_normal must be a non-zero 3-vector'
    if s.contact_force >= s.max_force:
        return f'contact_force ({s.contact_force}) must be below max_force ({s.max_force})'
    return None


@dataclass
class DriverSettings:
    """Control and safety settings of the driver (parameters of the joint_driver node)."""

    control_rate: float = param(1000.0, 'control and integration rate, Hz (simulated time)',
                                10.0, 20000.0)
    controller: str = param('linearizing', "'linearizing' = 'eq_3_17' (seed 000, PD inside D), "
                            "'eq_3_20' (computed torque, PD outside D: kp, kd in N m/rad) or "
                            "'pd' (PD with gravity compensation)", check=_check_controller)
    kp: float = param(400.0, 'position gain of the error dynamics e" + kd e\' + kp e = 0, 1/s^2',
                      0.0, 1e6)
    kd: float = param(40.0, 'velocity gain of the error dynamics, 1/s', 0.0, 1e4)
    path_tolerance: float = param(0.05, 'tracking error that aborts, m or rad per joint',
                                  1e-6, 10.0)
    encoders: bool = param(True, 'quantize measured positions to the encoder counts')
    controller_mass_error: float = param(0.0, "relative error of the controller model's masses "
                                         "(the controller's masses = plant's x (1 + this))",
                                         -0.9, 10.0)
    control_mode: str = param('position', "'position' (the trajectory, whatever the surface "
                              "does), 'hybrid' (seed 002 eq. 24-29: position on the surface "
                              "tangents and orientation, contact_force along the torch axis) or "
                              "'impedance' (eq. 18: the tip a mass-spring-damper about the "
                              "trajectory's, impedance_* parameters)", check=_check_mode)
    surface: bool = param(False, 'simulate the true surface the tool tip can touch (compliant)')
    surface_shape: str = param('plane', "'plane' (surface_point, surface_normal) or 'blade' "
                               "(the surface_measurement node's default blade and crater, "
                               "noiseless, moved surface_offset along its normal)",
                               check=_check_shape)
    surface_point: tuple = param((0.0, 0.0, -1.0), 'plane: a point of the true surface, m '
                                 '(roboturb_base)', -10.0, 10.0, 3)
    surface_normal: tuple = param((0.0, 0.0, 1.0), 'plane: its normal, out of the material',
                                  -1.0, 1.0, 3)
    surface_offset: float = param(0.0, 'the true surface moved along its normal (out of the '
                                  'material: towards the tool), m', -0.05, 0.05)
    surface_stiffness: float = param(3e4, 'normal stiffness of the surface, N/m', 1.0, 1e7)
    surface_damping: float = param(100.0, 'normal damping of the surface, N s/m', 0.0, 1e5)
    surface_friction: float = param(0.3, 'Coulomb friction coefficient tool/surface', 0.0, 2.0)
    surface_slip_speed: float = param(5e-3, 'below this sliding speed friction is viscous '
                                      '(mu F_n / slip speed, N s/m), m/s; the 1 kHz RK4 needs it '
                                      'above about mu F_n dt / (2.8 m_tip)', 1e-5, 1.0)
    contact_force: float = param(5.0, 'hybrid mode: force setpoint along the torch axis (into '
                                 'the surface), N', 0.0, 500.0)
    force_gain: float = param(20.0, 'hybrid mode: integral gain of the force law, 1/s',
                              0.0, 1000.0)
    normal_damping: float = param(200.0, 'hybrid mode: damping along the normal, N s/m',
                                  0.0, 1e5)
    impedance_mass: tuple = param((2.0, 2.0, 2.0, 0.02, 0.02, 0.02),
                                  'impedance mode: M_d diagonal (x, y, z in kg; rotations in '
                                  'kg m^2)', 1e-4, 1e3, 6)
    impedance_stiffness: tuple = param((4000.0, 4000.0, 4000.0, 20.0, 20.0, 20.0),
                                       'impedance mode: K_d diagonal (N/m; N m/rad)',
                                       0.0, 1e7, 6)
    impedance_damping_ratio: float = param(0.8, 'impedance mode: zeta of every axis, D_d = '
                                           '2 zeta sqrt(M_d K_d)', 0.0, 5.0)
    max_force: float = param(60.0, 'a normal force above this is a fault, N', 0.1, 1e4)
    max_depth: float = param(0.005, 'a penetration beyond this is a fault, m', 1e-5, 0.1)
    contact_lost_time: float = param(0.05, 'out of contact this long after contact: a fault, s',
                                     1e-3, 10.0)
    sensor_bias: tuple = param((0.0, 0.0, 0.0), 'wrist sensor bias (an untared sensor): the '
                               'force it reads with no load, N, torch_tip frame', -100.0, 100.0,
                               3)
    sensor_noise: float = param(0.05, 'wrist sensor noise on the normal force, N (one sigma)',
                                0.0, 10.0)
    continuous: bool = False               # control law in every RK4 stage (validation only)

    def height_field(self) -> HeightField:
        """The true surface (:mod:`roboturb_sim.surfaces`)."""
        if self.surface_shape == 'blade':
            return blade_field(offset=self.surface_offset)
        n = np.asarray(self.surface_normal, float)
        n = n / np.linalg.norm(n)
        return plane_field(np.asarray(self.surface_point, float) + self.surface_offset * n, n)

    def impedance_arrays(self) -> np.ndarray:
        """[M_d, D_d, K_d] diagonals (18,) of the impedance mode."""
        M = np.asarray(self.impedance_mass, float)
        K = np.asarray(self.impedance_stiffness, float)
        return np.concatenate([M, 2.0 * self.impedance_damping_ratio * np.sqrt(M * K), K])

    def contact_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(env [k, d, mu, v_slip], force [f_d, k_fi, d_n, f_max, depth_max, lost_max,
        noise]) for the compiled contact loop.
        """
        env = np.array([self.surface_stiffness, self.surface_damping, self.surface_friction,
                        self.surface_slip_speed])
        force = np.array([self.contact_force, self.force_gain, self.normal_damping,
                          self.max_force, self.max_depth, self.contact_lost_time,
                          self.sensor_noise])
        return env, force


@lru_cache(maxsize=8)
def _field_arrays(shape: str, offset: float, point: tuple, normal: tuple
                  ) -> tuple[np.ndarray, np.ndarray]:
    return DriverSettings(surface_shape=shape, surface_offset=offset, surface_point=point,
                          surface_normal=normal).height_field().arrays()


def surface_arrays(s: DriverSettings) -> tuple[np.ndarray, np.ndarray]:
    """The true surface's (geo, H) for the contact loop, cached (the blade takes ~50 ms: a
    node builds it before it takes the control loop's lock).
    """
    return _field_arrays(s.surface_shape, float(s.surface_offset),
                         tuple(map(float, s.surface_point)), tuple(map(float, s.surface_normal)))


class JointDriver:
    """The driver's state machine around the compiled control loop (simulated time)."""

    def __init__(self, plant: ArmModel, limits: Limits, counts: Optional[np.ndarray] = None,
                 settings: Optional[DriverSettings] = None,
                 q0: Optional[Sequence[float]] = None,
                 tool: Optional[np.ndarray] = None) -> None:
        """``tool``: T_last_tool (4, 4), the torch tip frame in the last link's (z: the torch
        axis, into the surface); contact needs it.
        """
        self.plant = plant
        T = np.eye(4) if tool is None else np.asarray(tool, float)
        if T.shape != (4, 4):
            raise ValueError(f'tool must be the 4 x 4 transform T_last_tool, got shape {T.shape}')
        self.tool = np.concatenate([T[:3, 3], T[:3, 2]])     # tip, torch axis (last link)
        self.R_last_tool = T[:3, :3].copy()
        self.settings = settings or DriverSettings()
        self.limits = limits
        n = plant.n
        self.counts = np.zeros(n) if counts is None else np.asarray(counts, float)
        self.q = np.zeros(n) if q0 is None else np.asarray(q0, float).copy()
        self.qd = np.zeros(n)
        self.u = np.zeros(n)
        self.t = 0.0
        self.state = IDLE
        self.last_error = ''
        self.plan: Optional[Plan] = None
        self.held: Optional[Plan] = None
        self.hold_since = 0.0
        self.max_err = np.zeros(n)
        self.contact_state = np.array([0.0, 0.0, -1.0, -1.0, 0.0])
        self.contact_F = np.zeros(3)            # force of the surface on the tool, base frame
        self.sq_err = 0.0
        self.err_samples = 0
        self.configure(self.settings)
        self._hold_here()
        self.state = IDLE

    def configure(self, settings: DriverSettings) -> None:
        reason = check_driver_settings(settings)
        if reason:
            raise ValueError(reason)
        self.settings = settings
        ctrl = self.plant.scaled(np.full(self.plant.n, 1.0 + settings.controller_mass_error))
        self._plant = self.plant.arrays()
        self._ctrl = ctrl.arrays()
        self._M0 = np.diag(mass_matrix(ctrl, self.q)).copy()
        self._field = surface_arrays(settings) if settings.surface else None

    @property
    def names(self) -> list[str]:
        return self.plant.names

    def measured(self) -> np.ndarray:
        """Encoder positions (quantized when counts are set)."""
        return encoders.quantize(self.q, self.counts)

    # --- trajectories ------------------------------------------------------------------------
    def validate(self, names: Sequence[str], t: np.ndarray, q: np.ndarray,
                 qd: Optional[np.ndarray], start: float) -> None:
        """Raise TrajectoryRejected with the reason (the motion in progress is unchanged)."""
        if list(names) != list(self.names):
            raise TrajectoryRejected(f'joint names {list(names)} are not {self.names}')
        if len(t) == 0:
            raise TrajectoryRejected('trajectory has no points')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))
                and (qd is None or np.all(np.isfinite(qd)))):
            raise TrajectoryRejected('trajectory has non-finite values')
        if np.any(np.diff(t) <= 0):
            k = int(np.argmax(np.diff(t) <= 0)) + 1
            raise TrajectoryRejected(f'time_from_start not strictly increasing at point {k}')
        if qd is not None and np.any(np.abs(qd[-1]) > 1e-9):
            raise TrajectoryRejected('the last point has a non-zero velocity')
        if start + t[-1] <= self.t:
            raise TrajectoryRejected(f'the trajectory ended at {start + t[-1]:.3f} s, '
                                     f'before now ({self.t:.3f} s)')
        L = self.limits
        for k, name in enumerate(self.names):
            lo, hi = q[:, k].min(), q[:, k].max()
            if lo < L.lower[k] or hi > L.upper[k]:
                raise TrajectoryRejected(f'{name} leaves its position limits '
                                         f'[{L.lower[k]}, {L.upper[k]}] (range {lo:.4f} .. '
                                         f'{hi:.4f})')
            if qd is not None and np.abs(qd[:, k]).max() > L.velocity[k]:
                raise TrajectoryRejected(f'{name} velocity {np.abs(qd[:, k]).max():.4f} above '
                                         f'its limit {L.velocity[k]}')

    def accept(self, names, t, q, qd=None, qdd=None, start: Optional[float] = None) -> None:
        """Replace the current motion (joint_trajectory_controller semantics); ``start`` is the
        absolute simulated time of time_from_start = 0 (None: now).
        """
        self.commit(self.prepare(names, t, q, qd, qdd, start))

    def prepare(self, names, t, q, qd=None, qdd=None, start: Optional[float] = None
                ) -> Prepared:
        """Validate and compute a trajectory's segments (raises TrajectoryRejected); this
        reads the state only for the checks, so it may run beside :meth:`advance`.
        """
        start = self.t if start is None else start
        t = np.asarray(t, float)
        q = np.asarray(q, float)
        qd = None if qd is None else np.asarray(qd, float)
        qdd = None if qdd is None else np.asarray(qdd, float)
        self.validate(names, t, q, qd, start)
        return prepare_plan(start + t, q, qd, qdd)

    def commit(self, prepared: Prepared) -> None:
        """Make a prepared trajectory the current motion, from the reference state now."""
        ref_q, ref_v, ref_a = self.reference()
        self.plan = commit_plan(prepared, self.t, ref_q, ref_v, ref_a)
        self.state = EXECUTING
        self.last_error = ''
        self.max_err[:] = 0.0
        self.sq_err, self.err_samples = 0.0, 0

    def reference(self):
        qr, vr, ar = (np.zeros(self.plant.n) for _ in range(3))
        if self.plan is None:
            return self.q.copy(), np.zeros(self.plant.n), np.zeros(self.plant.n)
        reference_at(self.plan.times, self.plan.coeffs, self.plan.final, self.t, qr, vr, ar)
        return qr, vr, ar

    def _hold_here(self) -> None:
        n = self.plant.n
        q = self.measured()
        self.plan = Plan(np.array([self.t, self.t + 1e-6]), np.zeros((1, 6, n)), q.copy())
        self.plan.coeffs[0, 0] = q

    def stop(self) -> str:
        if self.state == EXECUTING:
            self.held = self.plan
            self.hold_since = self.t
        self._hold_here()
        if self.state != FAULT:
            self.state = HOLDING
        return 'holding position'

    def start(self) -> str:
        if self.state == FAULT:
            raise TrajectoryRejected(f'in fault ({self.last_error}); send a new trajectory')
        if self.state == HOLDING and self.held is None:
            self.state = IDLE          # stopped while idle: nothing to resume, keep holding
            return 'nothing to resume; idle, holding position'
        if self.state != HOLDING:
            raise TrajectoryRejected(f'nothing to resume (state {self.state})')
        # resume: the held plan shifted by the time spent holding, from the current state
        shift = self.t - self.hold_since
        held = self.held
        self.held = None
        times = held.times + shift
        plan = Plan(times, held.coeffs.copy(), held.final)
        self.plan = plan
        self.state = EXECUTING
        return f'resumed, {plan.end - self.t:.3f} s left'

    # --- simulation --------------------------------------------------------------------------
    def advance(self, duration: float) -> None:
        """Run the control loop for ``duration`` simulated seconds."""
        s = self.settings
        dt = 1.0 / s.control_rate
        steps = int(round(duration / dt))
        if steps <= 0:
            return
        L = self.limits
        n = self.plant.n
        kp, kd = np.full(n, s.kp), np.full(n, s.kd)
        tol = np.full(n, s.path_tolerance) if self.state == EXECUTING else np.full(n, np.inf)
        counts = self.counts if s.encoders else np.zeros(n)
        err = self.max_err.copy()
        if s.surface:
            # force control only under a commanded trajectory: idle or holding, the arm holds
            # its posture (contract v2: it moves only when told to)
            mode = CONTROL_MODES[s.control_mode] if self.state == EXECUTING else POSITION
            env, force = s.contact_arrays()
            geo, H = self._field
            status, done, self.t = run_contact_steps(
                steps, dt, self.t, self.q, self.qd, self.plan.times, self.plan.coeffs,
                self.plan.final, self._plant, self._ctrl, mode, kp, kd,
                L.lower, L.upper, L.velocity, L.effort, tol, counts, self.tool, geo, H, env,
                np.concatenate([force, self.R_last_tool @ np.asarray(s.sensor_bias, float)]),
                s.impedance_arrays(),
                self.u, err, self.contact_F, self.contact_state)
        else:
            status, done, self.t = run_steps(
                steps, dt, self.t, self.q, self.qd, self.plan.times, self.plan.coeffs,
                self.plan.final, self._plant, self._ctrl, CONTROLLERS[s.controller], kp, kd,
                self._M0, L.lower, L.upper, L.velocity, L.effort,
                tol, counts, self.u, err, s.continuous)
        if self.state == EXECUTING:
            self.max_err = err
            qr, _, _ = self.reference()
            e = qr - self.measured()
            self.sq_err += float(e @ e)
            self.err_samples += 1
        if status in FAULT_TEXT:
            self.last_error = (f'{FAULT_TEXT[status]} at t = {self.t:.3f} s; holding '
                               f'(q = {np.round(self.q, 4).tolist()})')
            self.state = FAULT
            self._hold_here()
        elif status == DONE and self.state == EXECUTING:
            self.state = IDLE

    @property
    def rms_error(self) -> float:
        return math.sqrt(self.sq_err / max(self.err_samples, 1) / self.plant.n)


def step_response(plant: ArmModel, q_ref: Sequence[float], settings: DriverSettings,
                  duration: float, sample: float = 0.01, q0: Optional[Sequence[float]] = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arm from rest at q0 (default zeros) regulated to the constant reference q_ref with
    zero reference velocity and acceleration (seed 000, §5): times (N,), q, qd, u (N, n)
    sampled every ``sample`` s. Limits are wide open: this is a study of the control law.
    """
    n = plant.n
    wide = Limits(np.full(n, -1e3), np.full(n, 1e3), np.full(n, 1e3), np.full(n, 1e6))
    d = JointDriver(plant, wide, settings=settings, q0=q0)
    qr = np.asarray(q_ref, float)
    d.plan = Plan(np.array([0.0, 1e-9]), np.zeros((1, 6, n)), qr)
    d.plan.coeffs[0, 0] = qr
    d.state = EXECUTING
    steps = int(round(duration / sample))
    t, q, qd, u = (np.empty(steps + 1), np.empty((steps + 1, n)), np.empty((steps + 1, n)),
                   np.empty((steps + 1, n)))
    t[0], q[0], qd[0], u[0] = 0.0, d.q, d.qd, 0.0
    for k in range(1, steps + 1):
        d.advance(sample)
        t[k], q[k], qd[k], u[k] = d.t, d.q, d.qd, d.u
    return t, q, qd, u
