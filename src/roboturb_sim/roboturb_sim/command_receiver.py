"""The driver's command subscription in a child process (issue: safe execution, stalls).

rclpy takes a serialized message off DDS with the interpreter lock held: for a 100 000-point
trajectory (20 MB) that is 40-510 ms in which the driver's control tick cannot run, so
``/joint_states`` stops (the contract allows 3 periods, 30 ms). Here a child process holds the
subscription (same topic, same QoS, its own interpreter) and writes each serialized message to
a pipe; the driver reads the pipe in a thread (the reads release the lock) and decodes the bytes
as before (:func:`roboturb_msgs_py.trajectory.trajectory_from_serialized`).

Frames on the pipe: 8-byte little-endian length, then the CDR bytes. The child ends when its
standard input closes (the driver exited, even killed) or on SIGTERM.

    python -m roboturb_sim.command_receiver <topic> <node name> <namespace>
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import threading
from typing import Callable, Optional

_HEADER = struct.Struct('<Q')


def _write_all(fd: int, data) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_exact(f, n: int) -> Optional[bytearray]:
    buf = bytearray(n)
    view = memoryview(buf)
    got = 0
    while got < n:
        k = f.readinto(view[got:])
        if not k:
            return None
        got += k
    return buf


class CommandReceiver:
    """Start the child and call ``on_raw(bytes-like)`` from a reader thread for each message."""

    def __init__(self, topic: str, node_name: str, namespace: str,
                 on_raw: Callable[[bytearray], None],
                 on_exit: Callable[[int], None]) -> None:
        self.on_raw, self.on_exit = on_raw, on_exit
        self.closing = False
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'roboturb_sim.command_receiver', topic, node_name,
             namespace], stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0)
        self.thread = threading.Thread(target=self._read, name='command_receiver',
                                       daemon=True)
        self.thread.start()

    def _read(self) -> None:
        out = self.proc.stdout
        while True:
            head = _read_exact(out, _HEADER.size)
            if head is None:
                break
            body = _read_exact(out, _HEADER.unpack(head)[0])
            if body is None:
                break
            self.on_raw(body)
        code = self.proc.wait()
        if not self.closing:
            self.on_exit(code)

    def close(self) -> None:
        self.closing = True
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def main(argv: Optional[list[str]] = None) -> None:
    topic, node_name, namespace = (argv or sys.argv[1:])[:3]
    out = os.dup(sys.stdout.fileno())           # the pipe; nothing else may write to it
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from trajectory_msgs.msg import JointTrajectory

    from roboturb_msgs_py.qos import command_qos

    def watch_parent() -> None:
        while os.read(0, 4096):                 # b'' at EOF: the driver is gone
            pass
        os._exit(0)
    threading.Thread(target=watch_parent, daemon=True).start()
    os.nice(5)            # below the driver's control tick when the two cores are busy
    rclpy.init(args=['--ros-args'])
    node = Node(node_name, namespace=namespace or '/')

    def forward(raw: bytes) -> None:
        try:
            _write_all(out, _HEADER.pack(len(raw)))
            _write_all(out, raw)
        except OSError:                         # the driver closed the pipe
            os._exit(0)
    node.create_subscription(JointTrajectory, topic, forward, command_qos(), raw=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    os._exit(0)     # no interpreter finalization beside the parent watcher's blocking read


if __name__ == '__main__':
    main()
