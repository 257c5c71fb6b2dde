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

from test_safety import _stamps

SUBPROTOCOL = 'foxglove.sdk.v1'


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


async def _session(port: int, seconds: float, abort: bool) -> tuple[dict, dict, int]:
    """(serverInfo, {topic: channel}, messages received on /joint_states in ``seconds``)."""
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
        count, end = 0, time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                frame = await asyncio.wait_for(ws.recv(), max(0.01, end - time.monotonic()))
            except asyncio.TimeoutError:
                break
            if isinstance(frame, bytes) and frame[0] == 1:
                if struct.unpack_from('<I', frame, 1)[0] == 1:
                    count += 1
        if abort:
            ws.transport.abort()              # no close handshake: the client vanishes
        return info, channels, count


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
    info, channels, count = asyncio.run(_session(port, 2.0, abort=True))
    assert SUBPROTOCOL and info['name'] == 'roboturb'
    for topic, schema in (('/joint_states', 'sensor_msgs/msg/JointState'),
                          ('/tf', 'tf2_msgs/msg/TFMessage'),
                          ('/tf_static', 'tf2_msgs/msg/TFMessage'),
                          ('/roboturb/surface/grid', 'sensor_msgs/msg/PointCloud2'),
                          ('/roboturb/scene/markers', 'visualization_msgs/msg/MarkerArray'),
                          ('/robot_description', 'std_msgs/msg/String'),
                          ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')):
        c = channels[topic]
        assert c['schemaName'] == schema and c['encoding'] == 'cdr', c
        assert c['schemaEncoding'] == 'ros2msg'
    assert count >= 150, f'{count} joint states in 2 s (the driver publishes at 100 Hz)'
    # after the abrupt disconnect the graph runs on: joint_states as before, a new client served
    start = len(js)
    probe.spin_for(3.0)
    t = np.array([s for s, _ in js[start:]])
    assert len(t) > 250 and np.diff(t).max() < 0.050
    _, _, again = asyncio.run(_session(port, 1.0, abort=False))
    assert again >= 70
    assert bridge.alive()
