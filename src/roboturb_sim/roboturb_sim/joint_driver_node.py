"""joint_driver node: the simulated PXI controller of the Roboturb.

Accepts trajectory_msgs/JointTrajectory on its own ``~/joint_trajectory`` (reliable, volatile,
as joint_trajectory_controller: a new trajectory replaces the current one; time_from_start
counts from header.stamp, or from now when the stamp is zero; an invalid one is refused with
its reason and changes nothing). A (re)started driver holds its posture until commanded. Runs
linearizing control and the arm dynamics at ``control_rate`` (simulated time, ``time_scale``
times faster than the wall clock), publishes ``joint_states`` at ``publish_rate`` and the URDF
on ``robot_description`` (latched); ``~/stop`` holds, ``~/start`` resumes; state, last error,
tracking error and real-time factor on /diagnostics.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from roboturb_description.model import (
    park_configuration,
    roboturb_model,
)
from roboturb_description.scene import Scene, SceneError, describe_scene, scene_parameter
from roboturb_description.urdf import urdf_from_model
from roboturb_msgs_py import JOINT_NAMES, ContractError
from roboturb_msgs_py.diagnostics import ERROR, OK, WARN
from roboturb_msgs_py.joint_state import make_joint_state
from roboturb_msgs_py.names import (
    DRIVER_COMMAND_PRIVATE,
    NODE_JOINT_DRIVER,
    SERVICE_START,
    SERVICE_STOP,
    TOPIC_JOINT_STATES,
    TOPIC_ROBOT_DESCRIPTION,
    TOPIC_WRENCH,
)
from roboturb_msgs_py.node_tools import (
    DiagnosticsReporter,
    NodeParameters,
    Periodic,
    StartupRefused,
    guarded,
    run_node,
)
from roboturb_msgs_py.params import param
from roboturb_msgs_py.qos import command_qos, joint_states_qos, latched_qos
from roboturb_msgs_py.receiver import Receiver
from roboturb_msgs_py.trajectory import trajectory_from_serialized
from roboturb_msgs_py.wrench import make_wrench

from .arm import roboturb_arm
from .contact import WristSensor
from .driver import (
    EXECUTING,
    FAULT,
    DriverSettings,
    TrajectoryRejected,
    check_driver_settings,
    surface_arrays,
)
from .guard import GuardGeometry, guard_geometry
from .operational import link_frames

# share of a publish period a tick may spend simulating: the rest is for publishing, the
# command callbacks and the other processes of a loaded two-core machine, so that
# joint_states keep their rate
TICK_BUDGET = 0.5


def _check_scene(path: str) -> Optional[str]:
    try:
        _guard_geometry(path)
    except (SceneError, ValueError) as e:
        return str(e)
    return None


def _guard_geometry(path: str) -> tuple[Optional[Scene], GuardGeometry]:
    """The scene a scene_file value names and the guard's arrays for it."""
    scene = scene_parameter(path)
    return scene, guard_geometry(scene)


@dataclass
class JointDriverSettings(DriverSettings):
    """The joint_driver node's parameters: the driver's control settings and the node's rates."""

    publish_rate: float = param(100.0, 'joint_states rate, Hz (wall clock)', 1.0, 1000.0)
    time_scale: float = param(1.0, 'simulated seconds per wall second, at most: a tick '
                              f'simulates what it can afford in {TICK_BUDGET:.0%} of its period '
                              '(real_time_factor in /diagnostics)', 0.01, 100.0)
    command_process: bool = param(True, 'take ~/joint_trajectory off DDS in a child process, '
                                  'so that a large trajectory never stalls joint_states (read '
                                  'at start-up)')
    initial_positions: tuple = param(tuple(park_configuration(roboturb_model())),
                                     'joint positions at start-up (m, rad): the description\'s '
                                     'park posture, clear of the default scene and blade',
                                     -10.0, 10.0, 7)
    scene_file: str = param('', 'scene the guard keeps the arm clear of ("" = the installed '
                            'default scene, "none" = no obstacles)', check=_check_scene)

    def driver(self) -> DriverSettings:
        return DriverSettings(**{k: getattr(self, k) for k in DriverSettings.__dataclass_fields__})


class JointDriverNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_JOINT_DRIVER)
        self.diag = DiagnosticsReporter(self)
        self.params = NodeParameters(self, JointDriverSettings, check_all=self.check_settings,
                                     on_change=self.on_params_changed)
        self.arm = roboturb_arm()
        kin = self.arm.kin
        s = self.params.settings()
        self.scene, geometry = _guard_geometry(s.scene_file)
        try:
            self.driver = self.arm.driver(s.driver(), s.initial_positions, geometry)
        except ValueError as e:
            raise StartupRefused(str(e)) from None
        self._check_start_posture(s)
        self.get_logger().info(self.guard_text())
        self.R_last_tool = kin.T_tool[:3, :3]
        self.sensor = WristSensor(noise=s.sensor_noise * WristSensor.gain, seed=None)
        self._set_bias(s)
        self.pub = self.create_publisher(JointState, TOPIC_JOINT_STATES, joint_states_qos())
        self.wrench_pub = self.create_publisher(WrenchStamped, TOPIC_WRENCH, joint_states_qos())
        description = self.create_publisher(String, TOPIC_ROBOT_DESCRIPTION, latched_qos())
        description.publish(String(data=urdf_from_model(kin)))
        # the control tick runs on its own thread at publish_rate (node_tools.Periodic), as a
        # real controller's loop; the lock orders tick, acceptance and parameter changes
        self.lock = threading.Lock()
        # raw: decoded by trajectory_from_serialized, which never holds the interpreter lock
        # for long; taken off DDS in a child process, since rclpy's take of a 100 000-point
        # message holds this process's lock for up to 0.5 s (roboturb_msgs_py.receiver)
        self.receiver: Optional[Receiver] = None
        if s.command_process:
            self.receiver = Receiver(self.resolve_topic_name(DRIVER_COMMAND_PRIVATE),
                                     'trajectory_msgs/msg/JointTrajectory', 'command_qos',
                                     f'{self.get_name()}_command_receiver',
                                     self.get_namespace(), self.on_raw_command,
                                     self.on_receiver_exit)
            if not self.receiver.wait_ready(self):
                self.get_logger().warning('the command receiver process was not up within '
                                          '15 s')
        else:
            self._subscribe_here()
        self.create_service(Trigger, SERVICE_STOP, self.on_stop)
        self.create_service(Trigger, SERVICE_START, self.on_start)
        self.wall0 = self.last_tick = time.monotonic()
        self.ticks, self.max_gap = 0, 0.0
        self.owed = 0.0                        # simulated s owed to the next tick
        self.cost: dict[bool, float] = {}      # wall s per simulated s, by loop (surface)
        self.create_timer(1.0, self.report)
        self.driver.advance(0.0)
        self._load_kernels()
        self.report()
        self.control = Periodic('control', lambda: self.params['publish_rate'], self.tick,
                                self.context.ok)

    def _check_start_posture(self, s: JointDriverSettings) -> None:
        """Refuse to start with the tool inside the contact surface; say where the arm starts
        nearer than distmin to a wall.
        """
        d = self.driver
        if s.surface:
            depth = d.tip_depth(surface_arrays(s))
            if depth > 0.0:
                raise StartupRefused(
                    f'initial_positions put the tool tip {depth * 1e3:.2f} mm inside the '
                    f'contact surface ({s.surface_shape}); start clear of it (initial_positions, '
                    'surface_offset) and let a trajectory bring the tool to it')
        if d.guarding:
            clear, point, wall = d.clearance()
            if clear < d.geometry.distmin:
                self.get_logger().warning(
                    f'the arm starts with {point} {clear * 1e3:.1f} mm from {wall}, inside '
                    f'distmin: the guard accepts motion that leaves it or keeps its distance')

    def guard_text(self) -> str:
        """What the guard watches, for the log and /diagnostics."""
        d = self.driver
        if not d.settings.guard:
            return 'guard off (guard:=false): commanded motion is not checked against walls'
        if d.geometry.empty:
            return f'guard: nothing to watch, {describe_scene(self.scene)}'
        return (f'guard on: {describe_scene(self.scene)}; refuses motion closer than '
                f'{(d.geometry.distmin - d.settings.guard_tolerance) * 1e3:.1f} mm, stops the '
                f'arm inside {d.guard_margin * 1e3:.1f} mm')

    def _load_kernels(self) -> None:
        """Load every compiled function an operation calls (from numba's cache, 30-50 ms each)
        now, on a copy of the driver: a trajectory prepared and committed (the guard's checks
        at both), the control loop, the contact check and the contact loop; not inside the
        control loop's lock at the first trajectory or the first surface.
        """
        d = self.driver
        far = replace(d.settings, surface=True, surface_shape='plane',
                      surface_point=(0.0, 0.0, -5.0), surface_normal=(0.0, 0.0, 1.0),
                      controller='linearizing', continuous=False)
        n = len(d.names)
        try:
            for settings in (d.settings, far):
                probe = self.arm.driver(settings, d.q, d.geometry)
                if settings.surface:
                    probe.tip_depth(surface_arrays(settings))
                prepared = probe.prepare(d.names, np.array([1.0]), d.q[None].copy(),
                                         np.zeros((1, n)), np.zeros((1, n)), None)
                probe.commit(prepared)
                probe.advance(1e-2)
        except (TrajectoryRejected, ValueError) as e:
            # the real operation will say the same to whoever asks; here only the loading
            self.get_logger().warning(f'kernel loading stopped early: {e}')

    def _subscribe_here(self) -> None:
        self.create_subscription(JointTrajectory, DRIVER_COMMAND_PRIVATE, self.on_trajectory,
                                 command_qos(), raw=True)

    def on_receiver_exit(self, code: int) -> None:
        """The child process ended on its own: take the commands in this process from now."""
        if not self.context.ok():
            return
        self.diag.last_error = (f'the command receiver process exited (code {code}); taking '
                                'trajectories in the driver process from now on')
        self.get_logger().error(self.diag.last_error)
        self._subscribe_here()
        self.report()

    def destroy_node(self) -> None:
        if getattr(self, 'control', None) is not None:
            self.control.stop()
        if self.receiver is not None:
            self.receiver.close()
        super().destroy_node()

    def check_settings(self, s: JointDriverSettings) -> Optional[str]:
        """Combinations (driver.check_driver_settings) and what the driver cannot take now
        (:meth:`JointDriver.settings_refusal`: the control law and the contact change only while
        the arm is held; no surface that holds the tool inside it).
        """
        d = getattr(self, 'driver', None)
        if d is None:
            return check_driver_settings(s)
        if s.surface and check_driver_settings(s) is None:
            surface_arrays(s)          # sampled (50-75 ms) before the control loop's lock
        with self.lock:
            return d.settings_refusal(s.driver())

    def on_params_changed(self, names: list[str]) -> None:
        s = self.params.settings()
        self.sensor.noise = s.sensor_noise * self.sensor.gain
        self._set_bias(s)
        if s.surface:
            surface_arrays(s)                      # the blade is sampled outside the lock
        geometry = None
        if 'scene_file' in names:
            self.scene, geometry = _guard_geometry(s.scene_file)
        with self.lock:
            if geometry is not None:
                self.driver.set_geometry(geometry)
            self.driver.configure(s.driver())
        if set(names) & {'scene_file', 'guard', 'guard_margin', 'guard_tolerance'}:
            self.get_logger().info(self.guard_text())
            self.report()

    def _set_bias(self, s: JointDriverSettings) -> None:
        """The gauges' offset that reads ``sensor_bias`` with no load (the sensor is not tared)."""
        w = np.concatenate([np.asarray(s.sensor_bias, float), np.zeros(3)])
        self.sensor.bias = self.sensor.gain * (self.sensor.C_pinv @ w)

    def sim_time_of(self, stamp: tuple[int, int]) -> Optional[float]:
        """Simulated time of a ROS stamp (sec, nanosec); None for a zero stamp: 'now'."""
        if stamp == (0, 0):
            return None
        wall_now = self.get_clock().now().nanoseconds * 1e-9
        dt_wall = stamp[0] + stamp[1] * 1e-9 - wall_now
        return self.driver.t + dt_wall * self.params['time_scale']

    def on_trajectory(self, raw: bytes) -> None:
        guarded(self.diag, 'trajectory')(self._accept)(raw)

    def on_raw_command(self, raw: np.ndarray, length: int) -> None:
        self.on_trajectory(raw)         # (no size cap: the decoder refuses by point count)

    def _accept(self, raw: bytes) -> None:
        try:
            # decoding and the segments outside the lock; only the first segment inside it
            t0 = time.monotonic()
            stamp, arr = trajectory_from_serialized(raw, JOINT_NAMES)
            t1 = time.monotonic()
            prepared = self.driver.prepare(arr.names, arr.t, arr.positions, arr.velocities,
                                           arr.accelerations, self.sim_time_of(stamp))
            t2 = time.monotonic()
            with self.lock:
                note = self.driver.commit(prepared)
            self.get_logger().debug(f'accepted in {(t1 - t0) * 1e3:.0f} ms (decode) + '
                                    f'{(t2 - t1) * 1e3:.0f} ms (segments) + '
                                    f'{(time.monotonic() - t2) * 1e3:.0f} ms (commit)')
        except (ContractError, TrajectoryRejected) as e:
            self.diag.last_error = f'trajectory rejected: {e}'
            self.report()
            self.get_logger().warning(f'trajectory rejected: {e}; the current motion continues')
            return
        if note:
            self.get_logger().warning(note)
        self.get_logger().info(f'executing {len(arr.t)} points, {arr.t[-1]:.2f} s')
        self.report()

    def tick(self) -> None:
        d = self.driver
        before = d.state
        now = time.monotonic()
        gap = now - self.last_tick
        self.last_tick = now
        if gap > 3.0 / self.params['publish_rate'] and self.ticks > 0:
            self.max_gap = max(self.max_gap, gap)
            self.get_logger().warning(f'joint_states gap of {gap * 1e3:.0f} ms')
        self.ticks += 1
        try:
            self._simulate()
            with self.lock:
                q, qd, u = d.measured(), d.qd.copy(), d.u.copy()
                F_base = d.contact_F.copy() if d.settings.surface else np.zeros(3)
                q_true = d.q.copy()
            stamp = self.get_clock().now().to_msg()
            self.pub.publish(make_joint_state(JOINT_NAMES, stamp, q, qd, u))
            # the wrist sensor: the surface's force on the tool, in torch_tip (point contact at
            # the tip: no torque about it), through the eight gauges with their noise
            F_tool = np.zeros(3)
            if F_base.any():
                R, _ = link_frames(d.plant, q_true)
                F_tool = (R[-1] @ self.R_last_tool).T @ F_base
            w = self.sensor.measure(np.concatenate([F_tool, np.zeros(3)]))
            self.wrench_pub.publish(make_wrench(stamp, w[:3], w[3:]))
        except Exception as e:  # noqa: BLE001 - e.g. the context closing on SIGTERM
            if self.context.ok():
                self.get_logger().error(f'control tick failed: {e}')
            return
        if d.state != before:
            if d.state == FAULT:
                self.diag.last_error = d.last_error
                self.get_logger().error(d.last_error)
            self.report()

    def _simulate(self) -> None:
        """Advance the simulation by this tick's share of ``time_scale``, in whole control
        steps (a fraction of a step is owed to the next tick), as far as the tick's compute
        budget (TICK_BUDGET of the period) allows at the cost per simulated second measured so
        far; the rest is dropped: the simulation then runs slower than ``time_scale``
        (real_time_factor says by how much) and joint_states keep their rate.
        """
        d, rate = self.driver, self.params['publish_rate']
        dt = 1.0 / d.settings.control_rate
        self.owed += self.params['time_scale'] / rate
        if self.owed < dt:
            return
        # the position and the contact loops cost differently; untried, a loop is given one
        # period of simulated time (real time) to measure it
        loop = d.settings.surface
        cost = self.cost.get(loop, 0.0)
        affordable = TICK_BUDGET / rate / cost if cost > 0 else 1.0 / rate
        with self.lock:
            executing = d.state == EXECUTING
            # held by the brakes, nothing is simulated: the clock takes the whole share
            wanted = min(self.owed, affordable) if executing else self.owed
            steps = max(1, int(wanted / dt + 1e-9))
            start = time.monotonic()
            d.advance(steps * dt)
            spent = time.monotonic() - start
        if executing:
            # quick to rise (contact begins), slow to fall (one cheap tick proves little)
            self.cost[loop] = max(spent / (steps * dt), 0.7 * cost)
        self.owed -= steps * dt
        if self.owed >= dt:
            self.owed %= dt            # what the budget could not afford is dropped

    def report(self) -> None:
        d = self.driver
        wall = time.monotonic() - self.wall0
        values = {'sim_time_s': d.t, 'real_time_factor': d.t / wall if wall > 0 else 0.0,
                  'tracking_error_max': float(d.max_err.max()),
                  'tracking_error_rms': d.rms_error, 'max_publish_gap_ms': self.max_gap * 1e3,
                  'control_mode': d.settings.control_mode,
                  'contact_force_n': float(d.contact_state[4]) if d.settings.surface else 0.0,
                  'penetration_m': float(d.contact_state[3]) if d.settings.surface else 0.0,
                  'guard': self.guard_text(), 'clearance_m': d.clearance()[0],
                  'scene': describe_scene(self.scene)}
        if np.isfinite(d.motion_origin):            # a trajectory was accepted
            values['motion_origin_s'] = d.motion_origin
            values['motion_late_s'] = d.motion_late
        level = ERROR if d.state == FAULT else (OK if d.settings.guard else WARN)
        self.diag.report(level, f'{d.state}' + (f': {d.last_error}' if d.last_error else '')
                         + ('' if d.settings.guard else '; guard off (guard:=false)'),
                         values, state=d.state)

    def on_stop(self, request, response):
        with self.lock:
            response.message = self.driver.stop()
        response.success = True
        self.report()
        return response

    def on_start(self, request, response):
        try:
            with self.lock:
                response.message = self.driver.start()
            response.success = True
        except TrajectoryRejected as e:
            response.success, response.message = False, str(e)
        self.report()
        return response


def main(args=None) -> None:
    run_node(JointDriverNode, args, threads=2)


if __name__ == '__main__':
    main()
