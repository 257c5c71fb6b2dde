"""foxglove_bridge node: the graph's topics and /tf live in Foxglove, with no system ROS.

A Foxglove WebSocket server (the foxglove-sdk; protocol foxglove.sdk.v1, the successor of
foxglove.websocket.v1) on ``address``
:``port`` (default 127.0.0.1:8765) advertises one channel per topic of graph_tap.TOPICS with
its ros2msg schema, and /tf + /tf_static computed from /joint_states by the description's
transform tree; messages go out as the CDR that came off DDS. A client subscribing to a latched
topic (the grid, the plan, the markers, the description) gets its last message at once.

    ros2 run roboturb_bringup foxglove_bridge [--ros-args -p port:=8765 -p address:=0.0.0.0]

Then Foxglove (desktop, or app.foxglove.dev): Open connection, Foxglove WebSocket,
ws://localhost:8765; a 3D panel with the fixed frame roboturb_base shows the arm (from
/robot_description and /tf), the blade, the walls and the plan.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import Optional

import foxglove
from rclpy.node import Node

from roboturb_msgs_py.node_tools import (
    DiagnosticsReporter,
    NodeParameters,
    StartupRefused,
    run_node,
)
from roboturb_msgs_py.params import param

from .bag import message_definition
from .graph_tap import GraphTap


@dataclass
class BridgeSettings:
    """The bridge's parameters (read at start)."""

    port: int = param(8765, 'TCP port of the WebSocket server (read at start; 0: any free '
                      'port)', 0, 65535)
    address: str = param('127.0.0.1', 'address to listen on, read at start (0.0.0.0: every '
                         'interface)')


class FoxgloveSink:
    """graph_tap's Sink onto Foxglove channels; remembers the last message of latched topics."""

    def __init__(self) -> None:
        self.channels: dict[str, foxglove.Channel] = {}
        self.latched: dict[str, Optional[tuple[bytes, int]]] = {}
        self.lock = threading.Lock()

    def add_channel(self, topic: str, type_name: str, qos: str) -> int:
        schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                 data=message_definition(type_name).encode())
        channel = foxglove.Channel(topic, schema=schema, message_encoding='cdr')
        self.channels[topic] = channel
        if 'durability: 1' in qos:
            self.latched[topic] = None
        return channel.id()

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        data = bytes(data)
        if topic in self.latched:
            with self.lock:
                self.latched[topic] = (data, log_time_ns)
        self.channels[topic].log(data, log_time=log_time_ns)

    def wants(self, topic: str) -> bool:
        """A latched topic always (a later subscriber gets it); others while subscribed."""
        return topic in self.latched or self.channels[topic].has_sinks()

    def on_subscribe(self, client, channel) -> None:
        """A new subscriber of a latched topic gets its last message (as transient local)."""
        with self.lock:
            last = self.latched.get(channel.topic)
        if last is not None:
            self.channels[channel.topic].log(last[0], log_time=last[1])


class FoxgloveBridge(Node):
    def __init__(self) -> None:
        super().__init__('foxglove_bridge')
        self.diag = DiagnosticsReporter(self)
        self.params = NodeParameters(self, BridgeSettings)
        s = self.params.settings()
        self.sink = FoxgloveSink()
        try:
            self.server = foxglove.start_server(name='roboturb', host=s.address, port=s.port,
                                                server_listener=self.sink)
        except Exception as e:  # noqa: BLE001 - e.g. the port in use: a start-up refusal
            raise StartupRefused(f'no WebSocket server on {s.address}:{s.port}: {e}') from None
        GraphTap(self, self.sink)
        message = (f'serving {len(self.sink.channels)} channels on ws://{s.address}:'
                   f'{self.server.port}')
        self.diag.ok(message, {'port': self.server.port}, state='serving')
        self.get_logger().info(message)
        self.create_timer(1.0, self.diag.publish)

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args=None) -> None:
    run_node(FoxgloveBridge, args)


if __name__ == '__main__':
    main()
