"""rosbag2-compatible MCAP recording (contract v3, "Recording and viewing"), with the `mcap`
library: ros2msg schemas (the type's .msg text and its dependencies, as rosbag2 concatenates
them), CDR messages written as they came off DDS, one channel per topic with its QoS in the
channel's metadata (``offered_qos_profiles``, as rosbag2 writes it), and /tf + /tf_static
(``tf2_msgs/msg/TFMessage``, from its definition: the wheels carry no tf2_msgs) computed from
each /joint_states sample by the description's transform tree.

A file being written holds every finished chunk: a recorder killed without closing leaves a file
that a reader opens up to its last chunk.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path
from typing import Optional

import numpy as np
from mcap.writer import CompressionType, Writer

from roboturb_description.model import Model
from roboturb_description.tf_tree import link_transforms, quaternion_xyzw, static_transforms

TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
_TF_DEFINITIONS = {TF_MESSAGE: 'geometry_msgs/TransformStamped[] transforms\n'}
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_SEPARATOR = '=' * 80


def _msg_file(type_name: str) -> Path:
    """The .msg file of ``pkg/msg/Type`` in this interpreter's prefix or an ament prefix."""
    package, _, name = type_name.split('/')
    prefixes = [sys.prefix, *os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)]
    for prefix in prefixes:
        candidate = Path(prefix) / 'share' / package / 'msg' / f'{name}.msg'
        if prefix and candidate.is_file():
            return candidate
    raise FileNotFoundError(f'no definition of {type_name} (share/{package}/msg/{name}.msg)')


def _definition_text(type_name: str) -> str:
    return _TF_DEFINITIONS.get(type_name) or _msg_file(type_name).read_text()


def _dependencies(type_name: str, text: str) -> list[str]:
    """The complex field types of a .msg text, as full names, in order of appearance."""
    package = type_name.split('/')[0]
    out = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        field_type = re.split(r'[\[<\s]', line, maxsplit=1)[0]
        if field_type in _PRIMITIVES:
            continue
        if field_type == 'Header':
            field_type = 'std_msgs/Header'
        if '/' not in field_type:
            field_type = f'{package}/{field_type}'
        pkg, _, name = field_type.rpartition('/')
        full = f'{pkg.split("/")[0]}/msg/{name}'
        if full not in out:
            out.append(full)
    return out


def message_definition(type_name: str) -> str:
    """The ros2msg schema text of ``pkg/msg/Type`` as rosbag2 writes it: the type's definition,
    then each dependency (depth first) after a line of '=' and ``MSG: pkg/Type``.
    """
    parts, seen, order = [_definition_text(type_name)], {type_name}, []
    stack = list(reversed(_dependencies(type_name, parts[0])))
    while stack:
        dep = stack.pop()
        if dep in seen:
            continue
        seen.add(dep)
        text = _definition_text(dep)
        order.append((dep, text))
        stack.extend(reversed(_dependencies(dep, text)))
    for dep, text in order:
        pkg, _, name = dep.split('/')
        parts.append(f'{_SEPARATOR}\nMSG: {pkg}/{name}\n{text}')
    return '\n'.join(p.rstrip('\n') for p in parts) + '\n'


def qos_metadata(reliable: bool, transient_local: bool, depth: int) -> str:
    """A channel's ``offered_qos_profiles`` metadata (the YAML rosbag2 writes)."""
    never = '  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n'
    return ('- history: 1\n'
            f'  depth: {depth}\n'
            f'  reliability: {1 if reliable else 2}\n'
            f'  durability: {1 if transient_local else 2}\n'
            + never + never.replace('deadline', 'lifespan')
            + '  liveliness: 1\n'
            + never.replace('deadline', 'liveliness_lease_duration')
            + '  avoid_ros_namespace_conventions: false\n')


class BagWriter:
    """An MCAP file being written: ``add_channel`` once per topic, ``write`` each message."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, 'wb')
        # chunks of 1 MiB, uncompressed (zstd is optional for rosbag2 and adds a dependency)
        self._writer = Writer(self._file, compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library='roboturb_bringup')
        self._schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._closed = False

    def add_channel(self, topic: str, type_name: str, qos: str) -> int:
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                type_name, 'ros2msg', message_definition(type_name).encode())
        cid = self._writer.register_channel(topic, 'cdr', self._schemas[type_name],
                                            {'offered_qos_profiles': qos})
        self.channels[topic], self.counts[topic] = cid, 0
        return cid

    def wants(self, topic: str) -> bool:
        """A file keeps every message."""
        return True

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        self._writer.add_message(self.channels[topic], log_time_ns, bytes(data),
                                 publish_time_ns if publish_time_ns is not None
                                 else log_time_ns, self.counts[topic])
        self.counts[topic] += 1

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._writer.finish()
            self._file.close()


class TFEncoder:
    """/tf and /tf_static messages (CDR) of the model's transform tree, encoded from the
    TFMessage definition by mcap_ros2's dynamic serializer.
    """

    def __init__(self, model: Model) -> None:
        from mcap_ros2._dynamic import serialize_dynamic
        self.model = model
        self._encode = serialize_dynamic(TF_MESSAGE, message_definition(TF_MESSAGE))[TF_MESSAGE]

    def _message(self, transforms, sec: int, nanosec: int) -> bytes:
        items = []
        # one conversion for every transform: scipy's call costs more than its arithmetic
        quaternions = quaternion_xyzw(np.array([T[:3, :3] for _, _, T in transforms])
                                      .reshape(-1, 3, 3)) if transforms else []
        for (parent, child, T), (x, y, z, w) in zip(transforms, quaternions):
            items.append({'header': {'stamp': {'sec': sec, 'nanosec': nanosec},
                                     'frame_id': parent},
                          'child_frame_id': child,
                          'transform': {'translation': dict(zip('xyz', map(float, T[:3, 3]))),
                                        'rotation': {'x': float(x), 'y': float(y),
                                                     'z': float(z), 'w': float(w)}}})
        return self._encode({'transforms': items})

    def tf(self, q: np.ndarray, sec: int, nanosec: int) -> bytes:
        """The moving joints' transforms at positions q, stamped like their joint state."""
        return self._message(link_transforms(self.model, q), sec, nanosec)

    def tf_static(self, sec: int, nanosec: int) -> bytes:
        return self._message(static_transforms(self.model), sec, nanosec)
