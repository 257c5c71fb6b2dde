"""Big messages and signals against the running nodes, over real DDS (issue 23's figures).

    python bench/bench_big_messages.py [runs]

1. the largest /joint_states gap while the driver accepts a 200 000-point trajectory (40 MB);
2. the slowest parameter answer of the planner while a 2000 x 2000 grid (48 MB) arrives and is
   refused by its size;
3. the planner's exit time on SIGINT in the middle of a plan (151 x 301 grid).
Each run starts fresh processes in a leased ROS_DOMAIN_ID.
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from roboturb_description.model import park_configuration, roboturb_model
from roboturb_msgs_py import JOINT_NAMES, JointTrajectoryArrays, arrays_to_trajectory
from roboturb_msgs_py.processes import DomainLease, NodeProcess, ros_env
from roboturb_msgs_py.qos import joint_states_qos

TOOLS = Path(__file__).resolve().parents[1] / 'test' / 'tools'


class Probe:
    def __init__(self, domain: int) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = Node('bench_probe', context=self.ctx)
        self.exec = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.exec.add_node(self.node)

    def spin_until(self, cond, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > deadline:
                raise TimeoutError
            self.exec.spin_once(timeout_sec=0.02)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.exec.spin_once(timeout_sec=0.02)

    def call(self, cli, request, timeout: float = 5.0):
        fut = cli.call_async(request)
        self.spin_until(fut.done, timeout)
        return fut.result()

    def close(self) -> None:
        self.exec.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def stall_run(domain: int, logs: Path) -> float:
    q0 = np.array(park_configuration(roboturb_model()))
    goal = q0 + np.array([0.05, 0.0, 0.1, -0.1, 0.1, 0.0, 0.1])
    n = 200_000
    t = np.linspace(2000.0 / n, 2000.0, n)
    q = q0 + (goal - q0) * (t / t[-1])[:, None]
    v = np.gradient(q, t, axis=0)
    v[-1] = 0.0
    msg = arrays_to_trajectory(JointTrajectoryArrays(JOINT_NAMES, t, q, v, np.zeros_like(q)),
                               Header())
    drv = NodeProcess.ros_run('roboturb_sim', 'joint_driver_node', ros_env(domain), logs)
    probe = Probe(domain)
    try:
        stamps = []
        qos = joint_states_qos()
        qos.depth = 2000
        probe.node.create_subscription(JointState, 'joint_states', lambda m: stamps.append(
            m.header.stamp.sec + m.header.stamp.nanosec * 1e-9), qos)
        probe.spin_until(lambda: len(stamps) > 5, 60)
        cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
        probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30)
        probe.spin_for(2.0)
        start = len(stamps)
        cmd.publish(msg)
        probe.spin_for(8.0)
        return float(np.diff(stamps[start:]).max())
    finally:
        probe.close()
        drv.stop()


def parameter_run(domain: int, logs: Path) -> float:
    env = ros_env(domain)
    pl = NodeProcess.ros_run('roboturb_planner', 'planner_node', env, logs)
    probe = Probe(domain)
    peer = None
    try:
        cli = probe.node.create_client(GetParameters, '/planner/get_parameters')
        probe.spin_until(cli.service_is_ready, 60)
        probe.call(cli, GetParameters.Request(names=['dc']), 30)
        peer = NodeProcess.script(TOOLS / 'grid_peer.py', env, logs,
                                  ['publish', '2000', '2000', '3'])
        worst, end = 0.0, time.monotonic() + 12.0
        while time.monotonic() < end:
            t0 = time.monotonic()
            probe.call(cli, GetParameters.Request(names=['dc']))
            worst = max(worst, time.monotonic() - t0)
            probe.spin_for(0.02)
        return worst
    finally:
        probe.close()
        for p in (peer, pl):
            if p is not None:
                p.stop()


def sigint_run(domain: int, logs: Path) -> float:
    env = ros_env(domain)
    sm = NodeProcess.ros_run('roboturb_sim', 'surface_measurement_node', env, logs,
                             ['--ros-args', '-p', 'spacing:=0.001'])
    pl = NodeProcess.ros_run('roboturb_planner', 'planner_node', env, logs)
    probe = Probe(domain)
    try:
        cli = probe.node.create_client(SetParameters, '/planner/set_parameters')
        probe.spin_until(cli.service_is_ready, 60)
        probe.spin_for(4.0)               # the 151 x 301 grid arrives, its plan runs (~8 s)
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=0.0065)
        probe.call(cli, SetParameters.Request(parameters=[Parameter(name='dc', value=value)]))
        probe.spin_for(1.0)               # a plan surely running
        t0 = time.monotonic()
        os.kill(pl.proc.pid, signal.SIGINT)
        pl.wait(10)
        return time.monotonic() - t0
    finally:
        probe.close()
        pl.stop()
        sm.stop()


def main() -> None:
    runs = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    logs = Path(tempfile.mkdtemp(prefix='bench_big_'))
    for name, run, unit in (('largest /joint_states gap, 200 000-point trajectory', stall_run,
                             'ms'),
                            ('slowest planner parameter answer, 2000 x 2000 grid arriving',
                             parameter_run, 'ms'),
                            ('planner exit after SIGINT during a plan', sigint_run, 's')):
        values = []
        for _ in range(runs):
            with DomainLease() as lease:
                values.append(run(lease.domain_id, logs))
        scale = 1e3 if unit == 'ms' else 1.0
        text = ', '.join(f'{v * scale:.1f}' if unit == 'ms' else f'{v:.2f}' for v in values)
        print(f'{name}: {text} {unit} (max {max(values) * scale:.3g})', flush=True)


if __name__ == '__main__':
    main()
