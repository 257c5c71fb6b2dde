"""A subscription in a child process, for large messages (issue: safe execution, stalls).

rclpy takes a serialized message off DDS with the interpreter lock held: for a 100 000-point
trajectory (20 MB) that was 40-510 ms in which the driver's control tick could not run, and for
a 2000 x 2000 grid (48 MB) 160-370 ms in which the planner answered no parameter request. Here
a child process holds the subscription (same topic, same QoS, its own interpreter) and writes
each serialized message to a pipe; the node reads the pipe in a thread (the reads release the
lock) and decodes the bytes itself (e.g. :func:`roboturb_msgs_py.trajectory.
trajectory_from_serialized`, :func:`roboturb_msgs_py.pointcloud.cloud_from_serialized`). A
message longer than ``max_bytes`` is not forwarded whole: only its first HEAD_BYTES, enough for
the decoder to refuse it by its header, with its true length.

Frames on the pipe: 8-byte little-endian length of the message, 8-byte length of what follows
(the same, or HEAD_BYTES for a message over ``max_bytes``), then those bytes; a first frame of
two zeros says the child's subscription exists. The parent waits for it and for its own node to
see that subscription before it serves: a DDS participant joining pauses the writers of the
others for up to ~0.3 s (Fast DDS's matching; a parameter answer took 330 ms when the child
joined mid-plan), and that now happens during the parent's start-up. The child ends
when its standard input closes (the parent exited, even killed) or on SIGTERM. It runs in a
session of its own, so a signal to the parent's process group (Ctrl-C, a launcher's SIGINT)
reaches the parent only, which then ends the child by closing the pipe.

    python -m roboturb_msgs_py.receiver <topic> <package/msg/Type> <qos> <max bytes> <node>
        <namespace>
"""

from __future__ import annotations

import importlib
import os
import struct
import subprocess
import sys
import threading
import time
from typing import Callable, Optional

import numpy as np

_HEADER = struct.Struct('<QQ')
HEAD_BYTES = 4096


def _write_all(fd: int, data) -> None:
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_exact(f, n: int) -> Optional[np.ndarray]:
    """``n`` bytes of ``f`` (uint8 array), or None at its end. The buffer is not initialized:
    its pages are first touched by the reads, without the interpreter lock (a zeroed 40 MB
    bytearray held the lock for 60 ms: the driver's control tick stalled).
    """
    buf = np.empty(n, dtype=np.uint8)
    view = memoryview(buf)
    got = 0
    while got < n:
        k = f.readinto(view[got:])
        if not k:
            return None
        got += k
    return buf


class Receiver:
    """Start the child and call ``on_raw(raw, length)`` from a reader thread for each
    message: ``raw`` the serialized bytes as a uint8 array, ``length`` the message's length
    (more than len(raw): only the head of a message over ``max_bytes``).

    ``qos``: the name of a profile of :mod:`roboturb_msgs_py.qos` ('command_qos', ...).
    """

    def __init__(self, topic: str, msg_type: str, qos: str, node_name: str, namespace: str,
                 on_raw: Callable[[np.ndarray, int], None], on_exit: Callable[[int], None],
                 max_bytes: int = 1 << 62) -> None:
        self.on_raw, self.on_exit = on_raw, on_exit
        self.closing = False
        self.ready = threading.Event()
        self.topic = topic
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'roboturb_msgs_py.receiver', topic, msg_type, qos,
             str(max_bytes), node_name, namespace], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, bufsize=0, start_new_session=True)
        self.thread = threading.Thread(target=self._read, name=f'{node_name}', daemon=True)
        self.thread.start()

    def _read(self) -> None:
        out = self.proc.stdout
        while True:
            head = _read_exact(out, _HEADER.size)
            if head is None:
                break
            length, sent = _HEADER.unpack(head)
            if length == 0 and sent == 0:
                self.ready.set()
                continue
            body = _read_exact(out, sent)
            if body is None:
                break
            self.on_raw(body, length)
        code = self.proc.wait()
        if not self.closing:
            self.on_exit(code)

    def wait_ready(self, node, timeout: float = 15.0) -> bool:
        """Wait until the child's subscription exists and ``node`` (the parent's node) sees
        it; False if that took longer than ``timeout`` s (the node then serves anyway).
        """
        deadline = time.monotonic() + timeout
        if not self.ready.wait(timeout):
            return False
        while node.count_subscribers(self.topic) < 1:
            if time.monotonic() > deadline or self.proc.poll() is not None:
                return False
            time.sleep(0.02)
        return True

    def close(self) -> None:
        self.closing = True
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=3.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _message_class(name: str):
    package, _, cls = name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), cls)


def main(argv: Optional[list[str]] = None) -> None:
    topic, msg_type, qos, max_bytes, node_name, namespace = (argv or sys.argv[1:])[:6]
    max_bytes = int(max_bytes)
    out = os.dup(sys.stdout.fileno())           # the pipe; nothing else may write to it
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from roboturb_msgs_py import qos as profiles

    def watch_parent() -> None:
        while os.read(0, 4096):                 # b'' at EOF: the parent is gone
            pass
        os._exit(0)
    threading.Thread(target=watch_parent, daemon=True).start()
    os.nice(5)            # below the parent's own work when the two cores are busy
    # SIGTERM (close()) ends the process as its default action: nothing to clean up here
    rclpy.init(args=['--ros-args'], signal_handler_options=SignalHandlerOptions.NO)
    node = Node(node_name, namespace=namespace or '/')

    def forward(raw: bytes) -> None:
        sent = raw if len(raw) <= max_bytes else memoryview(raw)[:HEAD_BYTES]
        try:
            _write_all(out, _HEADER.pack(len(raw), len(sent)))
            _write_all(out, sent)
        except OSError:                         # the parent closed the pipe
            os._exit(0)
    node.create_subscription(_message_class(msg_type), topic, forward, getattr(profiles, qos)(),
                             raw=True)
    _write_all(out, _HEADER.pack(0, 0))         # ready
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
