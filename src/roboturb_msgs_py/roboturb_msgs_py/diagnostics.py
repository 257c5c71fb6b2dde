"""Builders for diagnostic_msgs/DiagnosticArray status messages (`/diagnostics`)."""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


def _format(value: object) -> str:
    if isinstance(value, float):
        return 'nan' if math.isnan(value) else f'{value:.9g}'
    return str(value)


def diagnostic_status(name: str, level: bytes, message: str,
                      values: Mapping[str, object] | None = None,
                      hardware_id: str = 'roboturb') -> DiagnosticStatus:
    """One status: ``level`` is OK/WARN/ERROR/STALE; values are key figures, formatted as text."""
    return DiagnosticStatus(
        level=level, name=name, message=message, hardware_id=hardware_id,
        values=[KeyValue(key=str(k), value=_format(v)) for k, v in (values or {}).items()])


def diagnostic_array(stamp: Time, statuses: Sequence[DiagnosticStatus]) -> DiagnosticArray:
    """A DiagnosticArray of these statuses stamped ``stamp``."""
    return DiagnosticArray(header=Header(stamp=stamp), status=list(statuses))


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The key/value pairs of a status as a dict."""
    return {kv.key: kv.value for kv in status.values}
