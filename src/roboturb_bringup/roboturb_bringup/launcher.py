"""The graph launcher (the role of `ros2 launch`, which the wheels lack): a context that owns the
ROS_DOMAIN_ID lease and the node processes, started with their installed config files.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional, Sequence

from roboturb_msgs_py.processes import DomainLease, NodeProcess, ros_env, stop_all

# (package, executable, config file) of each node of the graph, in start order.
NODES = {
    'surface_measurement': ('roboturb_sim', 'surface_measurement_node',
                            'surface_measurement.yaml'),
    'planner': ('roboturb_planner', 'planner_node', 'planner.yaml'),
    'ik': ('roboturb_ik', 'ik_node', 'ik.yaml'),
    'joint_driver': ('roboturb_sim', 'joint_driver_node', 'joint_driver.yaml'),
}


class NodeDied(RuntimeError):
    """A node of the graph exited; the message names it, its exit code and its log."""


def share_file(package: str, rel: str) -> str:
    """An installed file: ``share/<package>/<rel>``."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory(package), rel)


class Launcher:
    """Start nodes as processes in one domain (leased unless given); stop them all on exit."""

    def __init__(self, log_dir: Path, domain: Optional[int] = None, echo: bool = True) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._lease = DomainLease() if domain is None else None
        self._domain = domain
        self.echo = echo
        self.procs: dict[str, NodeProcess] = {}

    def __enter__(self) -> 'Launcher':
        if self._lease is not None:
            self._domain = self._lease.__enter__().domain_id
        self.env = ros_env(self._domain)
        return self

    def __exit__(self, *exc: object) -> None:
        stop_all(list(self.procs.values()))
        if self._lease is not None:
            self._lease.__exit__()

    @property
    def domain_id(self) -> int:
        return int(self._domain)

    def start(self, name: str, overrides: Sequence[str] = ()) -> NodeProcess:
        """Start one node of NODES with its config file and ``-p name:=value`` overrides."""
        package, exe, config = NODES[name]
        args = ['--ros-args', '--params-file', share_file(package, f'config/{config}')]
        for o in overrides:
            args += ['-p', o]
        p = NodeProcess.ros_run(package, exe, self.env, self.log_dir, args, name=name,
                                echo=self.echo)
        self.procs[name] = p
        return p

    def check_alive(self) -> None:
        for p in self.procs.values():
            if not p.alive():
                raise NodeDied(f'node {p.name} died (exit {p.proc.returncode}); log: '
                               f'{p.log_path}')
