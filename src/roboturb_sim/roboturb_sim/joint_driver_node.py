"""joint_driver node: the simulated PXI controller of the Roboturb.

Accepts trajectory_msgs/JointTrajectory on /roboturb/joint_trajectory with
joint_trajectory_controller's semantics (a new trajectory replaces the current one;
time_from_start counts from header.stamp, or from now when the stamp is zero), runs linearizing
control and the arm dynamics at ``control_rate`` (simulated time, ``time_scale`` times faster
than the wall clock), publishes /joint_states at ``publish_rate``; ``~/stop`` holds, ``~/start``
resumes; state, last error, tracking error and real-time factor on /diagnostics.
"""

from __future__ import annotations

import time
from typing import Optional

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from roboturb_msgs_py import JOINT_NAMES, ContractError, trajectory_to_arrays
from roboturb_msgs_py.diagnostics import ERROR, OK, WARN
from roboturb_msgs_py.joint_state import make_joint_state
from roboturb_msgs_py.names import (NODE_JOINT_DRIVER, SERVICE_START, SERVICE_STOP,
                                    TOPIC_JOINT_STATES, TOPIC_JOINT_TRAJECTORY)
from roboturb_msgs_py.node_tools import (DiagnosticsReporter, ParamSpec, declare_parameters,
                                         run_node)
from roboturb_msgs_py.qos import joint_states_qos, latched_qos
from roboturb_msgs_py.trajectory import duration_to_seconds

from roboturb_ik.models import load_model

from .driver import FAULT, DriverSettings, JointDriver, Limits, TrajectoryRejected
from .dynamics import roboturb_model


def _controller(v) -> Optional[str]:
    return None if v in ('linearizing', 'pd') else "controller must be 'linearizing' or 'pd'"


PARAMS = [
    ParamSpec('control_rate', 1000.0, 'control and integration rate, Hz (simulated time)',
              10.0, 20000.0),
    ParamSpec('publish_rate', 100.0, '/joint_states rate, Hz (wall clock)', 1.0, 1000.0),
    ParamSpec('time_scale', 1.0, 'simulated seconds per wall second', 0.01, 100.0),
    ParamSpec('controller', 'linearizing', "'linearizing' (eq. 3.17) or 'pd'", check=_controller),
    ParamSpec('kp', 400.0, 'position gain of the error dynamics, 1/s^2', 0.0, 1e6),
    ParamSpec('kd', 40.0, 'velocity gain of the error dynamics, 1/s', 0.0, 1e4),
    ParamSpec('path_tolerance', 0.05, 'tracking error that aborts, m or rad per joint',
              1e-6, 10.0),
    ParamSpec('encoders', True, 'quantize measured positions to the encoder counts'),
    ParamSpec('controller_mass_error', 0.0,
              "relative error of the controller model's masses", -0.9, 10.0),
    ParamSpec('initial_positions', [float(v) for v in load_model('roboturb').data['initial']],
              'joint positions at start-up (m, rad)', -10.0, 10.0, 7),
]


class JointDriverNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_JOINT_DRIVER)
        self.params = declare_parameters(self, PARAMS)
        self.diag = DiagnosticsReporter(self)
        kin = load_model('roboturb')
        lim = [kin.limits[n] for n in JOINT_NAMES]
        limits = Limits(np.array([x.lower for x in lim]), np.array([x.upper for x in lim]),
                        np.array([x.velocity for x in lim]), np.array([x.effort for x in lim]))
        self.driver = JointDriver(roboturb_model(), limits,
                                  np.array(kin.data['encoder_counts_per_unit'], float),
                                  self._settings(), self.params['initial_positions'])
        self.pub = self.create_publisher(JointState, TOPIC_JOINT_STATES, joint_states_qos())
        self.create_subscription(JointTrajectory, TOPIC_JOINT_TRAJECTORY, self.on_trajectory,
                                 latched_qos())
        self.create_service(Trigger, SERVICE_STOP, self.on_stop)
        self.create_service(Trigger, SERVICE_START, self.on_start)
        self.add_post_set_parameters_callback(self.on_params_set)
        self.wall0 = time.monotonic()
        self.sim0 = 0.0
        self.ticks = 0
        self.timer = self.create_timer(1.0 / self.params['publish_rate'], self.tick)
        self.create_timer(1.0, self.report)
        self.driver.advance(0.0)
        self.report()

    def _settings(self) -> DriverSettings:
        p = self.params
        return DriverSettings(control_rate=p['control_rate'], controller=p['controller'],
                              kp=p['kp'], kd=p['kd'], path_tolerance=p['path_tolerance'],
                              encoders=p['encoders'],
                              controller_mass_error=p['controller_mass_error'])

    def on_params_set(self, params) -> None:
        for p in params:
            self.params[p.name] = p.value
        self.driver.configure(self._settings())
        if any(p.name == 'publish_rate' for p in params):
            self.timer.cancel()
            self.timer = self.create_timer(1.0 / self.params['publish_rate'], self.tick)

    def sim_time_of(self, stamp) -> Optional[float]:
        """Simulated time of a ROS stamp (None for a zero stamp: 'now')."""
        if stamp.sec == 0 and stamp.nanosec == 0:
            return None
        wall_now = self.get_clock().now().nanoseconds * 1e-9
        dt_wall = duration_to_seconds(stamp) - wall_now
        return self.driver.t + dt_wall * self.params['time_scale']

    def on_trajectory(self, msg: JointTrajectory) -> None:
        try:
            arr = trajectory_to_arrays(msg, JOINT_NAMES)
            self.driver.accept(arr.names, arr.t, arr.positions, arr.velocities,
                               arr.accelerations, self.sim_time_of(msg.header.stamp))
        except (ContractError, TrajectoryRejected) as e:
            self.diag.report(WARN, f'trajectory rejected: {e}; the current motion continues')
            self.get_logger().warning(f'trajectory rejected: {e}')
            return
        self.get_logger().info(f'executing {len(arr.t)} points, {arr.t[-1]:.2f} s')
        self.report()

    def tick(self) -> None:
        before = self.driver.state
        self.driver.advance(self.params['time_scale'] / self.params['publish_rate'])
        self.ticks += 1
        q = self.driver.measured()
        self.pub.publish(make_joint_state(JOINT_NAMES, self.get_clock().now().to_msg(), q,
                                          self.driver.qd, self.driver.u))
        if self.driver.state != before:
            if self.driver.state == FAULT:
                self.get_logger().error(self.driver.last_error)
            self.report()

    def report(self) -> None:
        d = self.driver
        wall = time.monotonic() - self.wall0
        values = {'state': d.state, 'sim_time_s': d.t,
                  'real_time_factor': d.t / wall if wall > 0 else 0.0,
                  'tracking_error_max': float(d.max_err.max()),
                  'tracking_error_rms': d.rms_error, 'last_error': d.last_error or 'none'}
        level = ERROR if d.state == FAULT else OK
        self.diag.report(level, f'{d.state}' + (f': {d.last_error}' if d.last_error else ''),
                         values)

    def on_stop(self, request, response):
        response.message = self.driver.stop()
        response.success = True
        self.report()
        return response

    def on_start(self, request, response):
        try:
            response.message = self.driver.start()
            response.success = True
        except TrajectoryRejected as e:
            response.success, response.message = False, str(e)
        self.report()
        return response


def main(args=None) -> None:
    run_node(JointDriverNode, args)


if __name__ == '__main__':
    main()
