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
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Optional, Sequence

import numpy as np
from numba import njit

from roboturb_description import encoders
from roboturb_description.kernels import quantize
from roboturb_msgs_py.interpolation import segment_coefficients, trajectory_segments
from roboturb_msgs_py.params import param

from .articulated import aba
from .contact_loop import HYBRID, IMPEDANCE, POSITION, run_contact_steps, sense_contact
from .dynamics import (
    ArmModel,
    mass_matrix,
    rk4_combine,
    rk4_stage,
    rk4_step,
    rnea,
)
from .guard import GuardGeometry, guard_geometry, min_clearance
from .guard import check_motion as check_segments
from .link_poses import link_poses
from .loop_status import (
    DONE,
    F_DEPTH,
    F_FORCE,
    F_GUARD,
    FAULT_TEXT,
    RUNNING,
    command_status,
    commit_state,
    guard_status,
)
from .reference import reference_at
from .stability import control_law_refusal
from .surfaces import HeightField, blade_field, plane_field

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


@njit(cache=True)
def _control(t, q, qd, plan, ctrl, law, scratch):
    """Control torque at time t for state (q, qd) (measured through the encoders): plan =
    (times, coeffs, final) of the reference; ctrl: the controller's model (ArmArrays); law =
    (mode, kp, kd, M0, counts); scratch = (qr, vr, ar, qm), the reference and the measured
    joints written. Returns (torque, whether the reference has ended).
    """
    mode, kp, kd, M0, counts = law
    qr, vr, ar, qm = scratch
    n = q.shape[0]
    done = reference_at(plan[0], plan[1], plan[2], t, qr, vr, ar)
    v = np.empty(n)
    for j in range(n):
        qm[j] = quantize(q[j], counts[j])
        v[j] = ar[j] + kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
    if mode == EQ_3_17:
        u = rnea(ctrl, qm, qd, v)
    elif mode == EQ_3_20:
        u = rnea(ctrl, qm, qd, ar)                          # tau(q), eq. 3.19
        for j in range(n):
            u[j] += kd[j] * (vr[j] - qd[j]) + kp[j] * (qr[j] - qm[j])
    else:
        zero = np.zeros(n)
        u = rnea(ctrl, qm, zero, zero)                      # gravity compensation
        for j in range(n):
            u[j] += M0[j] * (kp[j] * (qr[j] - qm[j]) + kd[j] * (vr[j] - qd[j]))
    return u, done


@njit(cache=True)
def _rk4_continuous(clock, state, u, plan, models, law, scratch):
    """One RK4 step with the control law evaluated in every stage (an ideal continuous-time
    controller); clock = (dt, t), state = (q, qd), u the torque at the step's start, models =
    (plant, controller) (ArmArrays); the rest as :func:`_control`'s.
    """
    dt, t = clock
    q, qd = state
    P, ctrl = models
    a1 = aba(P, q, qd, u)
    q2, v2 = rk4_stage(q, qd, qd, a1, 0.5 * dt)
    u2, _ = _control(t + 0.5 * dt, q2, v2, plan, ctrl, law, scratch)
    a2 = aba(P, q2, v2, u2)
    q3, v3 = rk4_stage(q, qd, v2, a2, 0.5 * dt)
    u3, _ = _control(t + 0.5 * dt, q3, v3, plan, ctrl, law, scratch)
    a3 = aba(P, q3, v3, u3)
    q4, v4 = rk4_stage(q, qd, v3, a3, dt)
    u4, _ = _control(t + dt, q4, v4, plan, ctrl, law, scratch)
    a4 = aba(P, q4, v4, u4)
    return rk4_combine(q, qd, dt, (qd, v2, v3, v4), (a1, a2, a3, a4))


# nogil: the hold test runs it on a copy in another thread than the control loop's
@njit(cache=True, nogil=True)
def run_steps(clock, state, plan, models, law, limits, out, continuous, guard):
    """Advance clock = (steps, dt, t) control steps from simulated time t (state = (q, qd),
    changed in place).

    plan = (times, coeffs, final) of the reference; models = (plant, controller) (ArmArrays);
    law = (mode, kp, kd, M0, counts); limits = (lower, upper, vmax, emax, tol); out = (u: last
    torques, err: max |e|). The digital controller (continuous = False) holds its torque over
    each step (zero-order hold) while RK4 integrates the plant; continuous = True evaluates the
    control law in every RK4 stage (an ideal continuous-time controller, for validation
    against the analytic error dynamics). guard: the protective stop's walls
    (:func:`loop_status.guard_status`), checked after every step. Returns (status, steps done,
    time).
    """
    steps, dt, t = clock
    q, qd = state
    P = models[0]
    lower, upper, vmax, emax, tol = limits
    out_u, out_err = out
    n = q.shape[0]
    Rg = np.empty((n, 3, 3))
    pg = np.empty((n, 3))
    scratch = (np.empty(n), np.empty(n), np.empty(n), np.empty(n))     # qr, vr, ar, qm
    qr, qm = scratch[0], scratch[3]
    reached = False
    for s in range(steps):
        u, done = _control(t, q, qd, plan, models[1], law, scratch)
        status = command_status(qr, qm, u, tol, emax, out_err, out_u)
        if status != RUNNING:
            return status, s, t
        if continuous:
            qn, vn = _rk4_continuous((dt, t), state, u, plan, models, law, scratch)
        else:
            qn, vn = rk4_step(P, q, qd, u, dt)
        status = commit_state(q, qd, qn, vn, lower, upper, vmax)
        if status != RUNNING:
            return status, s, t
        t += dt
        status = guard_status(P, q, guard, Rg, pg)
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
    if s.surface and CONTROLLERS[s.controller] != EQ_3_17:
        return (f'controller {s.controller} is not available with surface:=true: the contact '
                'loop applies the linearizing law (eq. 3.17) in every control mode; set '
                'controller:=linearizing')
    if s.surface and s.continuous:
        return ('continuous (the control law in every RK4 stage) is not available with '
                'surface:=true: the contact loop holds the law over each control step')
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
    guard: bool = param(True, "check every commanded motion against the scene's walls and "
                        'stop the arm near one (false: no guard, for studies; said on '
                        '/diagnostics)')
    guard_margin: float = param(0.0, 'protective stop where a monitored point comes closer '
                                'than this to a wall while the arm moves, m (0: half the '
                                "scene's distmin)", 0.0, 1.0)
    guard_tolerance: float = param(1e-3, 'a commanded motion is refused where a monitored point '
                                   'comes closer than distmin less this to a wall, m (the IK '
                                   'holds a point at distmin at its samples; between them the '
                                   'interpolated motion of the default layer 1 cuts 0.47 mm into '
                                   'it)', 0.0, 0.01)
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


# the settings of the control law: they change only while the brakes hold the arm, and the
# brakes release only for a law that has held the arm at rest (JointDriver.hold_test)
CONTROLLER_FIELDS = ('controller', 'kp', 'kd', 'controller_mass_error', 'control_rate',
                     'encoders', 'continuous')
SURFACE_FIELDS = ('surface', 'surface_shape', 'surface_point', 'surface_normal',
                  'surface_offset')
HOLD_TEST_S = 0.5            # simulated s the control law holds the arm before a release
HOLD_TEST_REST = 1e-3        # m/s or rad/s: it must have come to rest by then


class JointDriver:
    """The driver's state machine around the compiled control loop (simulated time).

    The arm moves only while a commanded trajectory executes; idle, holding or in fault its
    brakes hold it where it stopped (ideal brakes: the posture is kept exactly, whatever the
    control settings). Every commanded motion is checked before it is accepted (limits of
    position, velocity and acceleration along the interpolated motion; the guard's clearance:
    :mod:`roboturb_sim.guard`), and the guard stops the arm near a wall while it moves.
    """

    def __init__(self, plant: ArmModel, limits: Limits, counts: Optional[np.ndarray] = None,
                 settings: Optional[DriverSettings] = None,
                 q0: Optional[Sequence[float]] = None,
                 tool: Optional[np.ndarray] = None,
                 geometry: Optional[GuardGeometry] = None) -> None:
        """``tool``: T_last_tool (4, 4), the torch tip frame in the last link's (z: the torch
        axis, into the surface); contact needs it. ``geometry``: the guard's walls and points
        (None: nothing to guard).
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
        self.arm = plant.arrays()[:4]
        self.geometry = geometry or guard_geometry(None, (), self.tool[:3])
        self.guard_state = np.array([0.0, np.inf, -1.0])
        self.stop_below = 0.0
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
        self._verified: Optional[tuple] = None   # the control law last seen holding the arm
        self.configure(self.settings)
        self._hold_here()
        self.state = IDLE

    def configure(self, settings: DriverSettings) -> None:
        reason = self.settings_refusal(settings)
        if reason:
            raise ValueError(reason)
        guard_changed = any(getattr(settings, f) != getattr(self.settings, f)
                            for f in ('guard', 'guard_margin', 'guard_tolerance'))
        self.settings = settings
        if guard_changed:
            self._arm_guard()
        ctrl = self.plant.scaled(np.full(self.plant.n, 1.0 + settings.controller_mass_error))
        self._plant = self.plant.arrays()
        self._ctrl = ctrl.arrays()
        self._M0 = np.diag(mass_matrix(ctrl, self.q)).copy()
        self._field = surface_arrays(settings) if settings.surface else None

    def settings_refusal(self, new: DriverSettings) -> Optional[str]:
        """Why ``new`` settings cannot be taken now, or None: a combination the driver cannot
        honour, the control law or the contact changed while the arm moves, or a surface that
        would press the tool beyond max_depth or max_force at the current posture.
        """
        reason = check_driver_settings(new)
        if reason:
            return reason
        old = self.settings
        if self.plan is None or any(getattr(new, f) != getattr(old, f)
                                    for f in CONTROLLER_FIELDS):
            reason = control_law_refusal(new.controller, new.kp, new.kd,
                                         new.controller_mass_error, new.control_rate,
                                         new.continuous, mass_matrix(self.plant, self.q),
                                         self.plant.names)
            if reason:
                return reason
        if self.plan is None:
            return None
        if self.state == EXECUTING:
            changed = [f for f in (*CONTROLLER_FIELDS, 'control_mode', 'surface')
                       if getattr(new, f) != getattr(old, f)]
            if changed:
                return (f'{", ".join(changed)} change only while the arm is held (idle, holding '
                        'or fault), not while a trajectory executes')
        if new.surface and any(getattr(new, f) != getattr(old, f) for f in SURFACE_FIELDS):
            depth = self.tip_depth(surface_arrays(new))
            force = depth * new.surface_stiffness
            if depth > new.max_depth or force > new.max_force:
                return (f'the surface would hold the tool tip {depth * 1e3:.2f} mm inside it '
                        f'({force:.1f} N) at the current posture, beyond max_depth '
                        f'{new.max_depth * 1e3:g} mm or max_force {new.max_force:g} N; move '
                        'the arm clear of it first')
        return None

    def set_geometry(self, geometry: GuardGeometry) -> None:
        """The guard's walls and points (the node's scene_file); a moving arm is guarded
        against the new walls from the next control step.
        """
        self.geometry = geometry
        self._arm_guard()

    @property
    def guarding(self) -> bool:
        return bool(self.settings.guard) and not self.geometry.empty

    @property
    def guard_margin(self) -> float:
        """Distance (m) below which a moving arm stops: guard_margin, or half of distmin."""
        return float(self.settings.guard_margin or 0.5 * self.geometry.distmin)

    def _guard(self) -> tuple:
        """The protective stop's arrays for the compiled loops (empty: nothing to guard)."""
        self.guard_state[0] = self.stop_below
        if not self.guarding:
            return (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                    self.guard_state)
        return (*self.geometry.arrays(), self.guard_state)

    def _arm_guard(self) -> float:
        """Set the protective stop for a motion starting now: guard_margin, or, for an arm
        already inside it, guard_tolerance nearer than it is (it may move away, not in).
        Returns the clearance now.
        """
        now = self.clearance()[0]
        self.stop_below = min(self.guard_margin, now - self.settings.guard_tolerance)
        return now

    def clearance(self, q: Optional[np.ndarray] = None) -> tuple[float, str, str]:
        """(smallest distance m, point, wall) of the monitored points at q (default: now)."""
        if self.geometry.empty:
            return np.inf, '', ''
        R, p = np.empty((self.plant.n, 3, 3)), np.empty((self.plant.n, 3))
        link_poses(*self.arm, np.asarray(self.q if q is None else q, float), R, p)
        d, k = min_clearance(R, p, self.geometry.arrays())
        return (float(d), *self.geometry.pair(int(k)))

    def tip_depth(self, field: tuple[np.ndarray, np.ndarray]) -> float:
        """Penetration (m, > 0 inside) of the tool tip into a surface (geo, H) at the current
        posture.
        """
        _, depth, _, _ = sense_contact(self._plant, self.q, np.zeros(self.plant.n), self.tool,
                                field[0], field[1], self.settings.contact_arrays()[0],
                                np.empty((6, self.plant.n)), 0.0, np.zeros(3))
        return float(depth)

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

    def check_motion(self, times: np.ndarray, coeffs: np.ndarray, origin: float,
                     closest: float = np.inf) -> None:
        """Raise TrajectoryRejected where the motion (segments) breaks a limit or, with the
        guard on, comes closer than distmin - guard_tolerance to a wall (a motion that starts
        nearer, at ``closest``, may not come nearer than that until it is clear); times in
        the message from ``origin``.
        """
        if len(coeffs) == 0:
            return
        threshold = None
        if self.guarding:
            threshold = self.geometry.distmin - self.settings.guard_tolerance
        L = self.limits
        found, _ = check_segments(times, coeffs, self.arm, self.geometry,
                                  (L.lower, L.upper, L.velocity, L.acceleration), threshold,
                                  joint_names=self.names, origin=origin,
                                  start_threshold=closest)
        if found is not None:
            raise TrajectoryRejected(found.reason)

    def accept(self, names, t, q, qd=None, qdd=None, start: Optional[float] = None) -> str:
        """Replace the current motion (joint_trajectory_controller semantics); ``start`` is the
        absolute simulated time of time_from_start = 0 (None: now). Returns what the
        acceptance changed besides the motion ('' or e.g. the fault it lifted).
        """
        return self.commit(self.prepare(names, t, q, qd, qdd, start))

    def prepare(self, names, t, q, qd=None, qdd=None, start: Optional[float] = None
                ) -> Prepared:
        """Validate and compute a trajectory's segments, and check the motion between its
        points (raises TrajectoryRejected); this reads the state only for the checks, so it may
        run beside :meth:`advance`.
        """
        on_commit = start is None
        start = self.t if start is None else start
        t = np.asarray(t, float)
        q = np.asarray(q, float)
        qd = None if qd is None else np.asarray(qd, float)
        qdd = None if qdd is None else np.asarray(qdd, float)
        self.validate(names, t, q, qd, start)
        prepared = prepare_plan(start + t, q, qd, qdd)
        prepared.start, prepared.on_commit = start, on_commit
        if self.state != EXECUTING:
            reason = self.hold_test()            # here, outside the control loop's lock
            if reason:
                raise TrajectoryRejected(reason)
        # an arm inside distmin (it starts there, or a protective stop left it there) may
        # move away or along, never nearer than it is
        self.check_motion(prepared.times[1:], prepared.coeffs[1:], start,
                          self.clearance()[0] - 1e-6)
        return prepared

    def commit(self, prepared: Prepared) -> str:
        """Make a prepared trajectory the current motion, from the reference state now: the
        segment from there to the first point ahead is checked here; a held arm's control law
        must first hold it at rest (:meth:`hold_test`, made by :meth:`prepare` and only
        repeated here if the arm stopped since). Raises TrajectoryRejected; returns a note on
        what the acceptance lifted ('' if nothing).
        """
        if self.state != EXECUTING:
            reason = self.hold_test()
            if reason:
                raise TrajectoryRejected(reason)
        if prepared.on_commit and self.t > prepared.start:
            # "now" is the acceptance: the time the checks took (and a large message's
            # decoding) does not eat into the first segment
            prepared.times += self.t - prepared.start
            prepared.start = self.t
        ref_q, ref_v, ref_a = self.reference()
        plan = commit_plan(prepared, self.t, ref_q, ref_v, ref_a)
        now, _, _ = self.clearance(ref_q)
        self.check_motion(plan.times[:2], plan.coeffs[:1], prepared.start, now - 1e-6)
        note = f'a new trajectory lifted the fault ({self.last_error})' \
            if self.state == FAULT else ''
        self.plan = plan
        self.held = None
        self.state = EXECUTING
        self.last_error = ''
        self._arm_guard()
        self.max_err[:] = 0.0
        self.sq_err, self.err_samples = 0.0, 0
        return note

    def hold_test(self) -> Optional[str]:
        """Why the brakes may not release, or None: the control law (as set) must hold the arm
        at rest at the current posture, on a copy for HOLD_TEST_S, without a fault (the path
        tolerance, the effort and velocity limits) and come to rest (every joint slower than
        HOLD_TEST_REST at the end); once per control-law setting. A model error's steady sag
        under gravity is a tracking error, allowed within the path tolerance.
        """
        s = self.settings
        key = tuple(getattr(s, f) for f in CONTROLLER_FIELDS)
        if key == self._verified:
            return None
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R_last_tool, self.tool[:3]
        probe = JointDriver(self.plant, self.limits, self.counts,
                            replace(s, surface=False, control_mode='position', guard=False),
                            self.q, tool=T)
        probe._hold_here(2.0 * HOLD_TEST_S)
        probe.state = EXECUTING
        probe.advance(HOLD_TEST_S)
        speed = float(np.abs(probe.qd).max())
        if probe.state == FAULT or speed > HOLD_TEST_REST:
            what = probe.last_error.split(' at t =')[0] if probe.state == FAULT else \
                f'a joint still moves at {speed:.2e} per s'
            law = ', '.join(f'{f}={getattr(s, f)}' for f in CONTROLLER_FIELDS[:4])
            return (f'the control law ({law}) does not hold the arm at rest ({what} after '
                    f'{HOLD_TEST_S:g} s); the brakes stay on')
        self._verified = key
        return None

    def reference(self):
        qr, vr, ar = (np.zeros(self.plant.n) for _ in range(3))
        if self.plan is None:
            return self.q.copy(), np.zeros(self.plant.n), np.zeros(self.plant.n)
        reference_at(self.plan.times, self.plan.coeffs, self.plan.final, self.t, qr, vr, ar)
        return qr, vr, ar

    def _hold_here(self, duration: float = 1e-6) -> None:
        """A plan that stays at the measured posture (for ``duration`` s, then at its end)."""
        self.plan = hold_plan(self.measured(), self.t, duration)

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
            lifted = self.last_error
            self.state, self.last_error, self.held = IDLE, '', None
            self._hold_here()
            return f'fault lifted ({lifted}); idle, the brakes hold the arm'
        if self.state == HOLDING and self.held is None:
            self.state = IDLE          # stopped while idle: nothing to resume, keep holding
            return 'nothing to resume; idle, holding position'
        if self.state != HOLDING:
            raise TrajectoryRejected(f'nothing to resume (state {self.state})')
        reason = self.hold_test()
        if reason:
            raise TrajectoryRejected(reason)
        # resume: the held plan shifted by the time spent holding, from the current state
        shift = self.t - self.hold_since
        held = self.held
        self.held = None
        times = held.times + shift
        plan = Plan(times, held.coeffs.copy(), held.final)
        self.plan = plan
        self.state = EXECUTING
        self._arm_guard()
        return f'resumed, {plan.end - self.t:.3f} s left'

    # --- simulation --------------------------------------------------------------------------
    def advance(self, duration: float) -> None:
        """Run the control loop for ``duration`` simulated seconds (the brakes hold the arm
        unless a trajectory executes).
        """
        s = self.settings
        dt = 1.0 / s.control_rate
        steps = int(round(duration / dt))
        if steps <= 0:
            return
        if self.state != EXECUTING:
            self._braked(steps * dt)
            return
        L = self.limits
        n = self.plant.n
        kp, kd = np.full(n, s.kp), np.full(n, s.kd)
        tol = np.full(n, s.path_tolerance)
        counts = self.counts if s.encoders else np.zeros(n)
        err = self.max_err.copy()
        guard = self._guard()
        plan = (self.plan.times, self.plan.coeffs, self.plan.final)
        limits = (L.lower, L.upper, L.velocity, L.effort, tol)
        if s.surface:
            env, force = s.contact_arrays()
            geo, H = self._field
            contact = (self.tool, geo, H, env,
                       np.concatenate([force,
                                       self.R_last_tool @ np.asarray(s.sensor_bias, float)]),
                       s.impedance_arrays())
            status, done, self.t = run_contact_steps(
                (steps, dt, self.t), (self.q, self.qd), plan, (self._plant, self._ctrl),
                (CONTROL_MODES[s.control_mode], kp, kd, counts), limits,
                (self.u, err, self.contact_F, self.contact_state), contact, guard)
        else:
            status, done, self.t = run_steps(
                (steps, dt, self.t), (self.q, self.qd), plan, (self._plant, self._ctrl),
                (CONTROLLERS[s.controller], kp, kd, self._M0, counts), limits, (self.u, err),
                s.continuous, guard)
        self.max_err = err
        qr, _, _ = self.reference()
        e = qr - self.measured()
        self.sq_err += float(e @ e)
        self.err_samples += 1
        if status in FAULT_TEXT:
            self._fault(status)
            self._braked(steps * dt - (done * dt))
        elif status == DONE:
            self.state = IDLE

    def _fault(self, status: int) -> None:
        what = FAULT_TEXT[status]
        if status == F_GUARD:
            point, wall = self.geometry.pair(int(self.guard_state[2]))
            what = (f'protective stop: {point} {self.guard_state[1] * 1e3:.1f} mm from {wall}, '
                    f'inside the guard\'s {self.guard_state[0] * 1e3:.1f} mm')
        self.last_error = (f'{what} at t = {self.t:.3f} s; the brakes hold the arm '
                           f'(q = {np.round(self.q, 4).tolist()})')
        self.state = FAULT
        self._hold_here()

    def _braked(self, duration: float) -> None:
        """The brakes hold the arm for ``duration`` s: the posture is kept, the drives give no
        torque; a surface the tool rests on still pushes on it (and can fault on max_force).
        """
        self.t += duration
        self.qd[:] = 0.0
        self.u[:] = 0.0
        s = self.settings
        if not s.surface:
            self.contact_F[:] = 0.0
            return
        geo, H = self._field
        env, force = s.contact_arrays()
        F, depth, fn, _ = sense_contact(self._plant, self.q, self.qd, self.tool, geo, H, env,
                                 np.empty((6, self.plant.n)), 0.0, np.zeros(3))
        self.contact_F[:] = F
        self.contact_state[3], self.contact_state[4] = depth, fn
        if self.state != FAULT and (fn > s.max_force or depth > s.max_depth):
            self._fault(F_FORCE if fn > s.max_force else F_DEPTH)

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
    d.plan = hold_plan(q_ref, 0.0, duration + 1.0)
    d.state = EXECUTING
    steps = int(round(duration / sample))
    t, q, qd, u = (np.empty(steps + 1), np.empty((steps + 1, n)), np.empty((steps + 1, n)),
                   np.empty((steps + 1, n)))
    t[0], q[0], qd[0], u[0] = 0.0, d.q, d.qd, 0.0
    for k in range(1, steps + 1):
        d.advance(sample)
        t[k], q[k], qd[k], u[k] = d.t, d.q, d.qd, d.u
    return t, q, qd, u
