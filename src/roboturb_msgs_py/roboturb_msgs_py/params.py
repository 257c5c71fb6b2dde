"""One declaration per node parameter, without ROS: default, description, range, check.

A node's parameters are the fields of a settings dataclass declared with :func:`param`; from
that one declaration come the ROS ParameterDescriptors (:mod:`roboturb_msgs_py.node_tools`),
the validation on set, the dataclass defaults the algorithms use, and the YAML defaults file
(:func:`yaml_defaults`). No ROS imports.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

Validator = Callable[[Any], Optional[str]]


@dataclass
class ParamSpec:
    """One parameter: default (its type fixes the ROS type), description, optional inclusive
    range (numbers and every element of number arrays), length of an array, validator.
    """

    name: str
    default: Any
    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    length: Optional[int] = None
    check: Optional[Validator] = None
    read_only: bool = False

    def validate(self, value: Any) -> Optional[str]:
        """Return the reason the value is rejected, or None."""
        is_seq = hasattr(value, '__len__') and not isinstance(value, (str, bytes))
        values = list(value) if is_seq else [value]
        if self.length is not None and isinstance(self.default, (list, tuple)) and \
                len(values) != self.length:
            return f'{self.name} needs {self.length} values, got {len(values)}'
        for v in values:
            if isinstance(v, float) and not math.isfinite(v):
                return f'{self.name} must be finite, got {v}'
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                if self.low is not None and v < self.low:
                    return f'{self.name} = {v} is below its minimum {self.low:g}'
                if self.high is not None and v > self.high:
                    return f'{self.name} = {v} is above its maximum {self.high:g}'
        if self.check is not None:
            reason = self.check(value)
            return f'{self.name}: {reason}' if reason else None
        return None

    def ros_default(self) -> Any:
        """The default as ROS parameter types take it (tuples become lists of floats)."""
        d = self.default
        if isinstance(d, tuple):
            return [float(v) if isinstance(v, (int, float)) else v for v in d]
        return d


def param(default: Any, description: str, low: Optional[float] = None,
          high: Optional[float] = None, length: Optional[int] = None,
          check: Optional[Validator] = None) -> Any:
    """A dataclass field that is also a node parameter (the one declaration of it)."""
    meta = {'param': dict(description=description, low=low, high=high, length=length,
                          check=check)}
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def specs_of(cls: type) -> list[ParamSpec]:
    """The ParamSpecs of a settings dataclass's :func:`param` fields, in declaration order."""
    out = []
    defaults = cls()
    for f in dataclasses.fields(cls):
        meta = f.metadata.get('param')
        if meta is None:
            continue
        out.append(ParamSpec(f.name, getattr(defaults, f.name), **meta))
    return out


def settings_from(cls: type, values: dict[str, Any]) -> Any:
    """An instance of the settings dataclass from parameter values (arrays become tuples where
    the default is a tuple).
    """
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name not in values:
            continue
        v = values[f.name]
        if isinstance(getattr(cls(), f.name), tuple):
            v = tuple(v)
        elif isinstance(v, (list, tuple)) or type(v).__name__ == 'array':
            v = list(v)
        kwargs[f.name] = v
    return cls(**kwargs)


def validate_values(specs: Sequence[ParamSpec], values: dict[str, Any]) -> Optional[str]:
    """The first reason one of the values is rejected, or None."""
    by_name = {s.name: s for s in specs}
    for name, v in values.items():
        spec = by_name.get(name)
        if spec is not None:
            reason = spec.validate(v)
            if reason:
                return reason
    return None


def _yaml_value(v: Any) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return '""' if v == '' else (f"'{v}'" if v[0] in '[{*&!|>%@`' else v)
    if isinstance(v, float):
        # YAML 1.1 (the ROS parameter parser) needs a dot in the mantissa: 1.0e-10, not 1e-10
        mantissa, _, exponent = repr(v).partition('e')
        if '.' not in mantissa and 'inf' not in mantissa and 'nan' not in mantissa:
            mantissa += '.0'
        return mantissa + ('e' + exponent if exponent else '')
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_yaml_value(x) for x in v) + ']'
    return str(v)


def yaml_defaults(node_name: str, specs: Sequence[ParamSpec], title: str) -> str:
    """The node's parameter file (ros__parameters) with every default and its description."""
    lines = [f'# {title}', '# Generated from the settings dataclass (one declaration per '
             'parameter): python -m roboturb_bringup.config_files', f'{node_name}:',
             '  ros__parameters:']
    for s in specs:
        rng = ''
        if s.low is not None or s.high is not None:
            rng = f' [{s.low if s.low is not None else -math.inf:g} .. ' \
                  f'{s.high if s.high is not None else math.inf:g}]'
        lines.append(f'    # {s.description}{rng}')
        lines.append(f'    {s.name}: {_yaml_value(s.ros_default())}')
    return '\n'.join(lines) + '\n'
