"""The Foxglove bridge (issue 27) with a plain WebSocket client (the `websockets` library):
advertised channels, a subscription at the driver's rate, an abrupt disconnect that does not
disturb the graph. The foxglove-sdk's server speaks foxglove.sdk.v1, the successor of
foxglove.websocket.v1 with the same messages (it refuses the older name with HTTP 400)."""

import asyncio
import json
import socket
import struct
import time

import numpy as np
import pytest
from test_safety import _stamps

SUBPROTOCOL = 'foxglove.sdk.v1'


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


async def _session(port: int, span: float, abort: bool) -> tuple[dict, dict, list]:
    """(serverInfo, {topic: channel}, the header stamps (s) of the /joint_states messages
    received until they span ``span`` seconds, or for at most 20 s: a loaded machine takes
    longer to deliver the same stream, a bridge that stops forwarding falls short)."""
    from websockets.asyncio.client import connect
    async with connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL],
                       max_size=None) as ws:
        info, channels = None, {}
        deadline = time.monotonic() + 20
        while (info is None or '/joint_states' not in channels or '/tf' not in channels) \
                and time.monotonic() < deadline:
            frame = await asyncio.wait_for(ws.recv(), 20)
            if isinstance(frame, str):
                msg = json.loads(frame)
                if msg['op'] == 'serverInfo':
                    info = msg
                elif msg['op'] == 'advertise':
                    channels.update({c['topic']: c for c in msg['channels']})
        await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': 1, 'channelId': channels['/joint_states']['id']},
            {'id': 2, 'channelId': channels['/tf']['id']}]}))
        stamps, end = [], time.monotonic() + 20
        while time.monotonic() < end and (not stamps or max(stamps) - min(stamps) < span):
            try:
                frame = await asyncio.wait_for(ws.recv(), max(0.01, end - time.monotonic()))
            except asyncio.TimeoutError:
                break
            # messageData: op 1, subscription id u32, log time u64, then the CDR (4 bytes of
            # encapsulation, then std_msgs/Header's stamp: sec i32, nanosec u32)
            if isinstance(frame, bytes) and frame[0] == 1:
                if struct.unpack_from('<I', frame, 1)[0] == 1:
                    sec, nanosec = struct.unpack_from('<iI', frame, 13 + 4)
                    stamps.append(sec + nanosec * 1e-9)
        if abort:
            ws.transport.abort()              # no close handshake: the client vanishes
        return info, channels, stamps


def _forwarded(received: list, published: list) -> tuple[int, int, float]:
    """(messages received, messages the driver published between the first and the last
    received, seconds spanned): the bridge's rate against the driver's own, measured on the
    same stamps, so a slow machine changes the span, not the verdict."""
    got = np.array(sorted(received))
    pub = np.array([s for s, _ in published])
    inside = pub[(pub >= got[0] - 1e-6) & (pub <= got[-1] + 1e-6)]
    return len(got), len(inside), float(got[-1] - got[0])


@pytest.mark.realtime
def test_the_bridge_serves_the_graph_and_tf_and_survives_an_abrupt_client(graph, probe):
    js = _stamps(probe)
    port = _free_port()
    procs = [graph.ros_run('roboturb_sim', 'surface_measurement_node'),
             graph.ros_run('roboturb_sim', 'joint_driver_node')]
    probe.spin_until(lambda: len(js) > 20, 60, 'joint states', procs)
    bridge = graph.ros_run('roboturb_bringup', 'foxglove_bridge',
                           ['--ros-args', '-p', f'port:={port}'])
    procs.append(bridge)
    probe.spin_until(lambda: 'serving' in ' '.join(probe.diag_text('foxglove_bridge')), 60,
                     'the bridge', procs)
    info, channels, received = asyncio.run(_session(port, 1.0, abort=True))
    assert SUBPROTOCOL and info['name'] == 'roboturb'
    for topic, schema in (('/joint_states', 'sensor_msgs/msg/JointState'),
                          ('/tf', 'tf2_msgs/msg/TFMessage'),
                          ('/tf_static', 'tf2_msgs/msg/TFMessage'),
                          ('/roboturb/surface/grid', 'sensor_msgs/msg/PointCloud2'),
                          ('/roboturb/scene/markers', 'visualization_msgs/msg/MarkerArray'),
                          ('/roboturb/surface/markers', 'visualization_msgs/msg/MarkerArray'),
                          ('/robot_description', 'std_msgs/msg/String'),
                          ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')):
        c = channels[topic]
        assert c['schemaName'] == schema and c['encoding'] == 'cdr', c
        assert c['schemaEncoding'] == 'ros2msg'
    # after the abrupt disconnect the graph runs on: joint_states as before, a new client served
    probe.spin_for(3.0)
    got, published, span = _forwarded(received, js)
    assert span >= 1.0 and got == published, \
        f'{got} of the driver\'s {published} joint states in {span:.2f} s'
    t = np.array([s for s, _ in js if s > max(received)])
    assert len(t) > 200 and np.diff(t).max() < 0.050
    _, _, again = asyncio.run(_session(port, 0.5, abort=False))
    probe.spin_for(1.0)
    got, published, span = _forwarded(again, js)
    assert span >= 0.5 and got == published, (got, published, span)
    assert bridge.alive()
