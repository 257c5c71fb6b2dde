"""CPU of each node of a settled, idle graph at its defaults (issue: a quiet graph).

Starts the four nodes as the launch file does (installed config, no extra parameters), waits
until the IK has published its preview and the driver publishes joint states, then reads each
process's CPU time (utime + stime from /proc, children such as the driver's command receiver
included) over a window of wall time.

    source scripts/env.sh && python bench/bench_idle_cpu.py [--seconds 20] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory

from roboturb_bringup.launcher import NODES, Launcher
from roboturb_msgs_py.qos import latched_qos

TICK = os.sysconf('SC_CLK_TCK')


def _tree(pid: int) -> list[int]:
    """The process pid and its descendants."""
    kids: dict[int, list[int]] = {}
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        kids.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        out.append(p)
        todo += kids.get(p, [])
    return out


def cpu_seconds(pid: int) -> float:
    total = 0
    for p in _tree(pid):
        try:
            fields = Path(f'/proc/{p}/stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        total += int(fields[11]) + int(fields[12])
    return total / TICK


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--seconds', type=float, default=20.0)
    ap.add_argument('--rounds', type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as logs, Launcher(Path(logs), echo=False) as L:
        for name in NODES:
            L.start(name)
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=L.domain_id)
        node = Node('bench_idle_cpu', context=ctx)
        got = []
        node.create_subscription(JointTrajectory, 'roboturb/joint_trajectory', got.append,
                                 latched_qos())
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + 300
        while not got and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.1)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        if not got:
            print('the graph did not settle (no preview within 300 s)')
            return 1
        time.sleep(5.0)                              # the solve's tail, logs
        print(f'idle graph, {a.seconds:g} s windows, % of one core:')
        for r in range(a.rounds):
            pids = {name: p.proc.pid for name, p in L.procs.items()}
            c0 = {n: cpu_seconds(pid) for n, pid in pids.items()}
            t0 = time.monotonic()
            time.sleep(a.seconds)
            dt = time.monotonic() - t0
            row = {n: 100.0 * (cpu_seconds(pid) - c0[n]) / dt for n, pid in pids.items()}
            print(f'  round {r + 1}: ' + ', '.join(f'{n} {v:.1f}' for n, v in row.items()))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
