"""Fixtures for the cross-process tests: an isolated domain and a process group torn down after."""

from pathlib import Path

import pytest

from roboturb_msgs_py.processes import DomainLease, NodeProcess, ros_env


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
        for p in reversed(self.procs):
            p.stop()


@pytest.fixture
def graph(ros_domain, tmp_path):
    g = Graph(ros_domain, tmp_path)
    yield g
    g.stop_all()
