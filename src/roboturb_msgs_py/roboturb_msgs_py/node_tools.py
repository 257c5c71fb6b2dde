"""Helpers every Roboturb node uses: declared, validated parameters and a /diagnostics reporter.

Parameters are declared from :class:`ParamSpec` entries with a ParameterDescriptor (description,
ranges) and validated in ``add_on_set_parameters_callback``: a bad value is rejected with its
reason and the node keeps its previous value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node

from .diagnostics import ERROR, OK, WARN, diagnostic_array, diagnostic_status
from .names import TOPIC_DIAGNOSTICS
from .qos import diagnostics_qos

Validator = Callable[[Any], Optional[str]]


@dataclass
class ParamSpec:
    """One parameter: default (its type fixes the ROS type), description, optional range
    (inclusive, numbers and every element of number arrays), length of an array, validator."""

    name: str
    default: Any
    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    length: Optional[int] = None
    check: Optional[Validator] = None
    read_only: bool = False

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(name=self.name, description=self.description,
                                read_only=self.read_only)
        if self.low is not None and self.high is not None and not isinstance(self.default, list):
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                d.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high),
                                                step=0)]
            elif isinstance(self.default, float):
                d.floating_point_range = [FloatingPointRange(from_value=float(self.low),
                                                             to_value=float(self.high), step=0.0)]
        return d

    def validate(self, value: Any) -> Optional[str]:
        """The reason the value is rejected, or None."""
        is_seq = hasattr(value, '__len__') and not isinstance(value, (str, bytes))
        values = list(value) if is_seq else [value]
        if self.length is not None and isinstance(self.default, list) and \
                len(values) != self.length:
            return f'{self.name} needs {self.length} values, got {len(values)}'
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                return f'{self.name} must be finite, got {v}'
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if self.low is not None and v < self.low:
                    return f'{self.name} = {v} is below its minimum {self.low}'
                if self.high is not None and v > self.high:
                    return f'{self.name} = {v} is above its maximum {self.high}'
        if self.check is not None:
            return self.check(value)
        return None


def declare_parameters(node: Node, specs: Sequence[ParamSpec]) -> dict[str, Any]:
    """Declare and validate every parameter (overrides from the command line or YAML included);
    install the set-parameters validator; return {name: value}. Raises ValueError on a bad
    start-up value."""
    by_name = {s.name: s for s in specs}
    values = {}
    for s in specs:
        p = node.declare_parameter(s.name, s.default, s.descriptor())
        reason = s.validate(p.value)
        if reason:
            raise ValueError(f'parameter {reason}')
        values[s.name] = p.value

    def on_set(params) -> SetParametersResult:
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            reason = spec.validate(p.value)
            if reason:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


class DiagnosticsReporter:
    """Publishes this node's status on /diagnostics: a level, a message and key figures."""

    def __init__(self, node: Node, name: Optional[str] = None) -> None:
        self.node = node
        self.name = name or node.get_fully_qualified_name()
        self.pub = node.create_publisher(DiagnosticArray, TOPIC_DIAGNOSTICS, diagnostics_qos())
        self.level, self.message, self.values = OK, 'starting', {}

    def report(self, level: bytes, message: str, values: Optional[dict] = None) -> None:
        self.level, self.message = level, message
        if values is not None:
            self.values = dict(values)
        self.publish()

    def ok(self, message: str, values: Optional[dict] = None) -> None:
        self.report(OK, message, values)

    def warn(self, message: str, values: Optional[dict] = None) -> None:
        self.node.get_logger().warning(message)
        self.report(WARN, message, values)

    def error(self, message: str, values: Optional[dict] = None) -> None:
        self.node.get_logger().error(message)
        self.report(ERROR, message, values)

    def publish(self) -> None:
        status = diagnostic_status(self.name, self.level, self.message, self.values)
        self.pub.publish(diagnostic_array(self.node.get_clock().now().to_msg(), [status]))


def run_node(node_class, args=None) -> None:
    """The demo_nodes_py main: init, spin until Ctrl-C or external shutdown, clean up."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
