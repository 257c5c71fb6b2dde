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
from dataclasses import replace
from typing import Optional, Sequence

import numpy as np

from roboturb_description import encoders
from roboturb_description.kernels import link_frames_into

from .contact_loop import run_contact_steps, sense_contact
from .control_loop import CONTROLLERS, run_steps
from .driver_settings import (
    CONTROL_MODES,
    CONTROLLER_FIELDS,
    SURFACE_FIELDS,
    DriverSettings,
    check_driver_settings,
    surface_arrays,
)
from .dynamics import (
    ArmModel,
    mass_matrix,
)
from .guard import GuardGeometry, empty_watch, guard_geometry, min_clearance
from .guard import check_motion as check_segments
from .loop_status import (
    DONE,
    F_DEPTH,
    F_FORCE,
    F_GUARD,
    FAULT_TEXT,
    new_loop,
)
from .reference import reference_at
from .stability import control_law_refusal
from .trajectory_plan import (
    Limits,
    Plan,
    Prepared,
    TrajectoryRejected,
    commit_plan,
    hold_plan,
    prepare_plan,
)

IDLE, EXECUTING, HOLDING, FAULT = 'idle', 'executing', 'holding', 'fault'
# status codes of the compiled loop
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
        self.arm = plant.arrays()
        self.geometry = geometry or guard_geometry(None, tool_offset=self.tool[:3])
        # the stop's margin, at a stop the distance and its pair, the clearance left (m)
        self.guard_state = np.array([0.0, np.inf, -1.0, 0.0])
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
        # the accepted trajectory's time_from_start = 0 (simulated s; NaN: none yet) and how
        # far the driver's clock had passed it at the acceptance (its points up to then passed)
        self.motion_origin = float('nan')
        self.motion_late = 0.0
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
        """The protective stop's (watched points and walls, (state, reach)) for the compiled
        loops (nothing to watch: the guard is off).
        """
        self.guard_state[0] = self.stop_below
        if not self.guarding:
            return empty_watch(), (self.guard_state, np.zeros(0))
        return self.geometry.arrays(), (self.guard_state, self.geometry.reach)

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
        a = self.arm
        link_frames_into(a.oR, a.op, a.ax, a.prism, np.asarray(self.q if q is None else q, float),
                         R, p)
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
        what the acceptance lifted or passed ('' if nothing).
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
        # a stamp already past: joint_trajectory_controller's semantics, the points before
        # now are passed (said in the note: a pass in contact that starts late misses its start)
        late = max(self.t - prepared.start, 0.0)
        passed = int(np.searchsorted(prepared.times[1:], self.t + 1e-12, side='right'))
        ref_q, ref_v, ref_a = self.reference()
        plan = commit_plan(prepared, self.t, ref_q, ref_v, ref_a)
        now, _, _ = self.clearance(ref_q)
        self.check_motion(plan.times[:2], plan.coeffs[:1], prepared.start, now - 1e-6)
        note = f'a new trajectory lifted the fault ({self.last_error})' \
            if self.state == FAULT else ''
        if passed > 1:
            started = (f'the trajectory started {late:.3f} s (simulated) after the time its '
                       f'stamp gave: its first {passed} points passed, the motion joins the next')
            note = f'{note}; {started}' if note else started
        self.motion_origin, self.motion_late = prepared.start, late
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
        probe.regulate(probe.measured(), 2.0 * HOLD_TEST_S)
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

    def regulate(self, q_ref: Sequence[float], duration: float) -> None:
        """Execute the constant reference q_ref (zero velocity and acceleration) for
        ``duration`` s from wherever the arm is, without acceptance's checks: a step response
        (seed 000, §5) or the hold test's probe. The node never calls it.
        """
        self.plan = hold_plan(np.asarray(q_ref, dtype=float), self.t, duration)
        self.state = EXECUTING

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
        watch, guard = self._guard()
        plan = (self.plan.times, self.plan.coeffs, self.plan.final)
        limits = (L.lower, L.upper, L.velocity, L.effort, tol)
        out = (self.u, err, self.contact_F, self.contact_state)
        law = (kp, kd, self._M0, counts)
        if s.surface:
            env, force = s.contact_arrays()
            geo, H = self._field
            contact = (self.tool, geo, H, env,
                       np.concatenate([force,
                                       self.R_last_tool @ np.asarray(s.sensor_bias, float)]),
                       s.impedance_arrays())
            loop = new_loop(plan, CONTROL_MODES[s.control_mode], False, law, limits, out,
                            contact, guard)
            run = run_contact_steps
        else:
            loop = new_loop(plan, CONTROLLERS[s.controller], s.continuous, law, limits, out,
                            None, guard)
            run = run_steps
        status, done, self.t = run((steps, dt, self.t), (self.q, self.qd), loop, self._plant,
                                   self._ctrl, watch)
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
