"""The main job's recorder node: the plan, every node's diagnostics (state read from key values,
never from message text), joint states and tool poses, plus the clients the job calls.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from roboturb_msgs_py import JOINT_NAMES
from roboturb_msgs_py.diagnostics import status_values
from roboturb_msgs_py.joint_state import joint_state_arrays
from roboturb_msgs_py.names import (
    TOPIC_DIAGNOSTICS,
    TOPIC_DRIVER_COMMAND,
    TOPIC_JOINT_STATES,
    TOPIC_PLAN,
    TOPIC_PLAN_MARKERS,
    TOPIC_TOOL_POSE,
    TOPIC_WRENCH,
)
from roboturb_msgs_py.qos import command_qos, diagnostics_qos, joint_states_qos, latched_qos
from roboturb_msgs_py.wrench import wrench_arrays


def _parameter(name: str, value: Any) -> Parameter:
    if isinstance(value, bool):
        v = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    elif isinstance(value, str):
        v = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, float):
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
    else:
        v = ParameterValue(type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                           double_array_value=[float(x) for x in value])
    return Parameter(name=name, value=v)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class Recorder(Node):
    """Records what the job needs and calls the graph's services."""

    def __init__(self, **kwargs) -> None:
        super().__init__('main_job_recorder', **kwargs)
        self.last_q: Optional[np.ndarray] = None
        self.plan: Optional[PointCloud2] = None
        self.plan_markers: Optional[MarkerArray] = None
        self.diag: dict[str, dict[str, str]] = {}
        self.joint_states: list[tuple[float, np.ndarray]] = []    # (stamp, positions)
        self.recording = False
        # a sample stamped before this (wall s) is the tail of the motion before: a queued
        # message can arrive after the diagnostics that said the motion had ended
        self.record_from = 0.0
        self.poses: list[tuple[float, list[float]]] = []
        self.create_subscription(PointCloud2, TOPIC_PLAN, self._on_plan, latched_qos())
        self.create_subscription(MarkerArray, TOPIC_PLAN_MARKERS, self._on_plan_markers,
                                 latched_qos())
        self.create_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, self._on_diag,
                                 diagnostics_qos())
        self.create_subscription(JointState, TOPIC_JOINT_STATES, self._on_js, joint_states_qos())
        self.create_subscription(PoseStamped, TOPIC_TOOL_POSE, self._on_pose, 50)
        # contact passes: the wrist force and the joints, by header stamp (the driver stamps
        # both with the same tick)
        self.create_subscription(WrenchStamped, TOPIC_WRENCH, self._on_wrench,
                                 joint_states_qos())
        self.recording_contact = False
        self.contact_js: list[tuple[float, np.ndarray]] = []
        self.contact_wrench: list[tuple[float, np.ndarray]] = []
        # (stamp, sim time, state, the accepted trajectory's origin or NaN)
        self.driver_clock: list[tuple[float, float, str, float]] = []
        self.command = self.create_publisher(JointTrajectory, TOPIC_DRIVER_COMMAND, command_qos())
        self.seen_joint_states = 0
        # every client the job calls, made now and kept: an endpoint made later is matched by
        # every participant while the driver runs, and Fast DDS then held the driver's
        # /joint_states writer for ~330 ms (a gap seen at the move to the start)
        self._job_clients: dict[tuple[type, str], object] = {}
        for node in ('ik', 'joint_driver'):
            self._client(SetParameters, f'/{node}/set_parameters')
        for service in ('/ik/solve', '/ik/execute'):
            self._client(Trigger, service)

    def _on_plan(self, msg: PointCloud2) -> None:
        self.plan = msg

    def _on_plan_markers(self, msg: MarkerArray) -> None:
        self.plan_markers = msg

    def marker_points(self, ns: str) -> np.ndarray:
        """The points (M, 3) of the plan markers in namespace ``ns`` (none: (0, 3))."""
        pts = [(p.x, p.y, p.z) for m in (self.plan_markers.markers if self.plan_markers else [])
               if m.ns == ns for p in m.points]
        return np.array(pts, dtype=float).reshape(-1, 3)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            values = status_values(s)
            values['_level'] = str(int.from_bytes(s.level, 'little') if isinstance(s.level, bytes)
                                   else s.level)
            values['_message'] = s.message
            self.diag[s.name.lstrip('/')] = values
            if self.recording_contact and s.name.lstrip('/') == 'joint_driver':
                try:
                    self.driver_clock.append((_stamp(msg), float(values['sim_time_s']),
                                              values.get('state', ''),
                                              float(values.get('motion_origin_s', 'nan'))))
                except (KeyError, ValueError):
                    pass

    def _on_js(self, msg: JointState) -> None:
        self.seen_joint_states += 1
        self.last_q = joint_state_arrays(msg, JOINT_NAMES)[0]
        if self.recording and _stamp(msg) >= self.record_from:
            self.joint_states.append((_stamp(msg), self.last_q))
        if self.recording_contact:
            self.contact_js.append((_stamp(msg), self.last_q))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        if self.recording_contact:
            self.contact_wrench.append((_stamp(msg), wrench_arrays(msg)[0]))

    def _on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        self.poses.append((time.monotonic(), [p.x, p.y, p.z]))

    def value(self, node: str, key: str, default: str = '') -> str:
        """A key value of a node's last diagnostics status."""
        return self.diag.get(node, {}).get(key, default)

    def number(self, node: str, key: str, default: float = float('nan')) -> float:
        try:
            return float(self.value(node, key))
        except ValueError:
            return default

    # --- calls, each completed by spinning this node ------------------------------------------
    def _client(self, srv_type: type, service: str):
        """This node's client of ``service`` (made once)."""
        key = (srv_type, service)
        if key not in self._job_clients:
            self._job_clients[key] = self.create_client(srv_type, service)
        return self._job_clients[key]

    def set_parameters(self, node: str, values: dict, spin: Callable) -> list[str]:
        """Set parameters of a node; the reasons of any refusals."""
        cli = self._client(SetParameters, f'/{node}/set_parameters')
        spin(cli.service_is_ready, 30, f'/{node}/set_parameters')
        fut = cli.call_async(SetParameters.Request(
            parameters=[_parameter(k, v) for k, v in values.items()]))
        spin(fut.done, 30, f'setting the {node} parameters')
        return [r.reason for r in fut.result().results if not r.successful]

    def trigger(self, service: str, spin: Callable, timeout: float) -> tuple[bool, str]:
        cli = self._client(Trigger, service)
        spin(cli.service_is_ready, 30, service)
        fut = cli.call_async(Trigger.Request())
        spin(fut.done, timeout, service)
        return fut.result().success, fut.result().message
