"""Fixtures for the cross-process tests: an isolated domain, a process group torn down after,
and a probe node in the test process."""

import time
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from roboturb_msgs_py.names import (
    TOPIC_DIAGNOSTICS,
    TOPIC_JOINT_STATES,
    TOPIC_JOINT_TRAJECTORY,
    TOPIC_PLAN,
    TOPIC_PLAN_MARKERS,
)
from roboturb_msgs_py.processes import DomainLease, NodeProcess, ros_env, stop_all
from roboturb_msgs_py.qos import diagnostics_qos, joint_states_qos, latched_qos


def pytest_configure(config):
    config.addinivalue_line(
        'markers', 'realtime: asserts a wall-clock pace or latency (the driver\'s 100 Hz, the '
        'time scale of a simulated motion, a parameter answered within 100 ms); scripts/test.sh '
        'runs these after the others, one at a time, so that no other test\'s graph shares '
        'the machine with them')


@pytest.fixture
def ros_domain():
    """An ROS_DOMAIN_ID leased for this test alone."""
    with DomainLease() as lease:
        yield lease.domain_id


class Graph:
    """The processes a test started; all stopped at teardown, logs kept in tmp_path."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        self.domain_id = domain_id
        self.log_dir = log_dir
        self.env = ros_env(domain_id)
        self.procs: list[NodeProcess] = []

    def ros_run(self, package, executable, args=(), name=None) -> NodeProcess:
        p = NodeProcess.ros_run(package, executable, self.env, self.log_dir, args, name)
        self.procs.append(p)
        return p

    def script(self, path, args=(), name=None) -> NodeProcess:
        p = NodeProcess.script(path, self.env, self.log_dir, args, name)
        self.procs.append(p)
        return p

    def stop_all(self) -> None:
        stop_all(self.procs)

    def tracebacks(self) -> list[str]:
        """The output of every process that printed a Python traceback, with its name."""
        return [f'--- {p.name}:\n{p.output()[-4000:]}' for p in self.procs
                if 'Traceback (most recent call last)' in p.output()]


@pytest.fixture
def graph(ros_domain, tmp_path):
    """The test's processes; at the end, whatever the test did to them, none may have
    printed a traceback (bad input ends in a reason, never in a stack a user sees)."""
    g = Graph(ros_domain, tmp_path)
    yield g
    g.stop_all()
    found = g.tracebacks()
    assert not found, 'a node printed a traceback:\n' + '\n'.join(found)


class Probe:
    """An rclpy node in the test process, in the test's domain, recording topics."""

    def __init__(self, domain_id: int) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = Node('probe', context=self.ctx)
        self.got = {'plan': [], 'markers': [], 'traj': [], 'diag': [], 'js': []}
        n = self.node
        n.create_subscription(PointCloud2, TOPIC_PLAN, self.got['plan'].append, latched_qos())
        n.create_subscription(MarkerArray, TOPIC_PLAN_MARKERS, self.got['markers'].append,
                              latched_qos())
        n.create_subscription(JointTrajectory, TOPIC_JOINT_TRAJECTORY, self.got['traj'].append,
                              latched_qos())
        n.create_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, self.got['diag'].append,
                              diagnostics_qos())
        n.create_subscription(JointState, TOPIC_JOINT_STATES,
                              lambda m: self.got['js'].append(time.monotonic()),
                              joint_states_qos())
        self.exec = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.exec.add_node(n)

    def spin_until(self, cond, timeout, what, procs=()):
        deadline = time.monotonic() + timeout
        while not cond():
            for p in procs:
                assert p.alive(), f'{p.name} died:\n{p.output()}'
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            self.exec.spin_once(timeout_sec=0.05)

    def call_idempotent(self, client, request, timeout, what, procs=(), resend_after=5.0):
        """Call a service whose request may be repeated (parameter get/set) and wait for the
        answer, sending it again every ``resend_after`` s: a DDS service can be matched while its
        reply path is not yet (the client's reply reader undiscovered), and such a first reply is
        lost (ros2/rmw_fastrtps#238, ros2/rmw_cyclonedds#187)."""
        self.spin_until(client.service_is_ready, timeout, f'{what}: service', procs)
        deadline = time.monotonic() + timeout
        while True:
            fut = client.call_async(request)
            resend = min(time.monotonic() + resend_after, deadline)
            while not fut.done() and time.monotonic() < resend:
                for p in procs:
                    assert p.alive(), f'{p.name} died:\n{p.output()}'
                self.exec.spin_once(timeout_sec=0.05)
            if fut.done():
                return fut.result()
            client.remove_pending_request(fut)
            if time.monotonic() >= deadline:
                logs = ''.join(f'\n--- {p.name}:\n{p.output()[-3000:]}' for p in procs)
                raise AssertionError(f'timed out waiting for {what}{logs}')

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.exec.spin_once(timeout_sec=0.02)

    def diag_text(self, name):
        return [s.message for a in self.got['diag'] for s in a.status
                if s.name.lstrip('/') == name]

    def close(self):
        self.exec.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)




@pytest.fixture
def probe(graph):
    p = Probe(graph.domain_id)
    yield p
    p.close()
