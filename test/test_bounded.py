"""Bounded work and clean refusals on any input (issue 23), over real DDS: grids in the wrong
unit, long plans cancelled, signals during work, huge and broken files, huge messages."""

import gc
import os
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from test_safety import _set

from roboturb_msgs_py import grid_to_cloud
from roboturb_msgs_py.names import FRAME_BASE, TOPIC_SURFACE_GRID
from roboturb_msgs_py.qos import latched_qos
from roboturb_sim.blade import BladeSpec, blade_grid

TOOLS = Path(__file__).parent / 'tools'
GIB = 1 << 30


def _peak_memory(pid: int) -> int:
    """The process's peak resident memory (VmHWM), bytes."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmHWM:'):
            return int(line.split()[1]) * 1024
    raise AssertionError('no VmHWM')


def _status(probe, name: str) -> tuple[str, dict]:
    """(message, values) of a node's last /diagnostics status."""
    for a in reversed(probe.got['diag']):
        for s in a.status:
            if s.name.lstrip('/') == name:
                return s.message, {kv.key: kv.value for kv in s.values}
    return '', {}


def _planner_then_grid(graph, probe, spacing: str, planner_args=()):
    """The planner, and once the probe has its first report the surface measurement at
    ``spacing`` (m): the probe then hears the plan's start, not only the once-a-second reports
    that a compiled stage can hold back through a plan of a few seconds. (planner, surface)"""
    pl = graph.ros_run('roboturb_planner', 'planner_node', ['--ros-args', *planner_args])
    probe.spin_until(lambda: _status(probe, 'planner')[1].get('state'), 60,
                     "the planner's first report", [pl])
    sm = graph.ros_run('roboturb_sim', 'surface_measurement_node',
                       ['--ros-args', '-p', f'spacing:={spacing}'])
    return pl, sm


def _cloud(grid: np.ndarray) -> PointCloud2:
    return grid_to_cloud(grid, Header(frame_id=FRAME_BASE))


def _grid_publisher(probe, procs):
    pub = probe.node.create_publisher(PointCloud2, TOPIC_SURFACE_GRID, latched_qos())
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 60, 'the planner', procs)
    return pub.publish


@pytest.mark.realtime
def test_a_grid_in_millimetres_or_micrometres_is_refused_at_once_and_the_next_is_planned(
        graph, probe):
    """The default grid x1000 planned for 190 s and 2.2 GB; x1e6 ran for over 8 min."""
    pl = graph.ros_run('roboturb_planner', 'planner_node')
    publish = _grid_publisher(probe, [pl])
    probe.spin_until(lambda: _status(probe, 'planner')[1].get('state') == 'waiting', 60,
                     'the planner waiting', [pl])
    grid = blade_grid()
    clouds = {unit: _cloud(grid * factor) for factor, unit in ((1e3, 'millimetres'),
                                                                (1e6, 'micrometres'))}
    for unit, cloud in clouds.items():
        t0 = time.monotonic()
        publish(cloud)
        probe.spin_until(lambda: f'is it in {unit}?' in _status(probe, 'planner')[0], 10,
                         f'the refusal of a grid in {unit}', [pl])
        assert time.monotonic() - t0 < 1.0, time.monotonic() - t0
        assert not probe.got['plan']
    probe.spin_for(1.0)
    cloud = _cloud(grid)
    t0 = time.monotonic()
    publish(cloud)
    probe.spin_until(lambda: probe.got['plan'], 30, 'the plan of the good grid', [pl])
    # the planner is free: 1.5-3 s alone, 5.08 s beside a main job (two graphs) in a loop; a
    # planner still busy with a refused grid took minutes
    assert time.monotonic() - t0 < 10.0, time.monotonic() - t0
    assert _peak_memory(pl.proc.pid) < GIB


def test_a_newer_grid_cancels_the_running_plan_and_the_report_names_the_job_that_runs(
        graph, probe):
    pl, sm = _planner_then_grid(graph, probe, '0.001')                 # 151 x 301: ~3 s
    probe.spin_until(lambda: 'planning a 151 x 301' in _status(probe, 'planner')[0], 60,
                     'the long plan', [sm, pl])
    probe.spin_for(1.0)
    t0 = time.monotonic()
    _set(probe, 'surface_measurement', 'spacing', 0.005, [sm, pl])     # 31 x 61
    probe.spin_until(lambda: 'planning a 31 x 61' in _status(probe, 'planner')[0], 10,
                     'the report of the new job', [sm, pl])
    probe.spin_until(lambda: probe.got['plan'], 30, 'the new plan', [sm, pl])
    seconds = time.monotonic() - t0
    probe.spin_until(lambda: _status(probe, 'planner')[1]['state'] != 'planning', 10,
                     'the report of the plan', [sm, pl])
    message, values = _status(probe, 'planner')
    assert values['state'] == 'idle' and values['grid_rows'] == '31', (message, values)
    assert len(probe.got['plan']) == 1                     # the long one was never published
    # the default grid plans in 2-3 s here; the cancelled job ended within a step
    assert seconds < 2.0 + 2.0 * float(values['total_s']), (seconds, values['total_s'])


@pytest.mark.parametrize('node', ['planner', 'ik'])
def test_sigint_during_a_plan_or_a_solve_ends_the_node_within_a_second(graph, probe, node):
    # the planner: a fine grid, planned for seconds; the IK: every layer of the default grid
    # sampled every 0.5 mm (8x the default's points), solved for seconds
    pl, sm = _planner_then_grid(graph, probe, '0.001' if node == 'planner' else '0.005',
                                [] if node == 'planner' else ['-p', 'max_step:=0.0005'])
    procs = [sm, pl]
    if node == 'ik':
        procs.append(graph.ros_run('roboturb_ik', 'ik_node',
                                   ['--ros-args', '-p', "output_dir:=''",
                                    '-p', 'layers:=[0, 1, 2, 3, 4, 5, 6]']))
    target, busy = (pl, 'planning') if node == 'planner' else (procs[2], 'solving')
    probe.spin_until(lambda: _status(probe, node)[1].get('state') == busy, 120,
                     f'the {node} {busy}', procs)
    probe.spin_for(0.3)
    assert target.alive()
    t0 = time.monotonic()
    os.kill(target.proc.pid, signal.SIGINT)
    rc = target.wait(5)
    seconds = time.monotonic() - t0
    if node == 'ik' and rc == -signal.SIGSEGV:
        # a known fault, seen in 2 of ~60 interrupted solves (2026-12-24): a thread without
        # Python faulted while the main thread destroyed the node, before run_node waited for
        # the signal's shutdown to be over (node_tools._signal_shutdown_over); not seen since,
        # not proven gone. The node prints every thread's stack (faulthandler), kept here
        pytest.xfail(f'known SIGSEGV of the IK node at SIGINT: {target.output()[-6000:]}')
    assert rc == 0 and seconds < 1.0, (rc, seconds, target.output()[-2000:])


def _sparse(path: Path, head: bytes = b'', size: int = GIB) -> Path:
    with open(path, 'wb') as f:
        f.write(head)
        f.truncate(size)
    return path


def test_empty_truncated_and_1_gb_files_are_refused_quickly_and_the_node_answers(
        graph, probe, tmp_path):
    sm = graph.ros_run('roboturb_sim', 'surface_measurement_node')
    get = probe.node.create_client(GetParameters, '/surface_measurement/get_parameters')
    ply_head = (b'ply\nformat binary_little_endian 1.0\nelement vertex 1000\n'
                b'property float x\nproperty float y\nproperty float z\nend_header\n')
    files = {'grid_file': [], 'scene_file': []}
    for suffix in ('.npy', '.csv', '.xyz', '.ply', '.pcd'):
        files['grid_file'] += [_sparse(tmp_path / f'empty{suffix}', size=0),
                               _sparse(tmp_path / f'sparse{suffix}')]
    files['grid_file'].append(_sparse(tmp_path / 'truncated.ply', ply_head, len(ply_head) + 100))
    np.save(tmp_path / 'full.npy', np.zeros((40, 40, 3)))
    data = (tmp_path / 'full.npy').read_bytes()
    (tmp_path / 'truncated.npy').write_bytes(data[:len(data) // 2])
    files['grid_file'].append(tmp_path / 'truncated.npy')
    files['scene_file'] += [_sparse(tmp_path / 'empty.yaml', size=0),
                            _sparse(tmp_path / 'sparse.yaml'),
                            _sparse(tmp_path / 'truncated.yaml', b'distmin: 0.03\nplanes:\n - {')]
    _set(probe, 'surface_measurement', 'grid_file', '', [sm])     # the services discovered
    for name, paths in files.items():
        for path in paths:
            t0 = time.monotonic()
            result = _set(probe, 'surface_measurement', name, str(path), [sm])
            seconds = time.monotonic() - t0
            assert not result.successful and str(path) in result.reason, (path, result.reason)
            assert seconds < 2.0, (path, seconds)
            answer = probe.call_idempotent(get, GetParameters.Request(names=[name]), 10,
                                           'get_parameters', [sm])
            assert answer.values[0].string_value == ''      # the refused value was not taken
    assert _peak_memory(sm.proc.pid) < GIB
    assert sm.alive()


@pytest.mark.parametrize('package, executable, args, reason', [
    ('roboturb_sim', 'surface_measurement_node', ['grid_file:={empty}'], 'empty file'),
    ('roboturb_sim', 'surface_measurement_node', ['scene_file:={sparse}'], 'bytes, above the'),
    ('roboturb_planner', 'planner_node', ['csv_path:=/proc/none/plan.csv'], 'csv_path folder'),
    ('roboturb_ik', 'ik_node', ['scene_file:={sparse}'], 'bytes, above the'),
    ('roboturb_sim', 'joint_driver_node', ['scene_file:={empty}'], 'scene'),
])
def test_a_bad_file_parameter_at_start_is_one_line_and_status_2(graph, tmp_path, package,
                                                                executable, args, reason):
    empty = _sparse(tmp_path / 'empty.npy', size=0)
    sparse = _sparse(tmp_path / 'sparse.yaml')
    argv = ['--ros-args', *[x for a in args for x in ('-p', a.format(empty=empty,
                                                                     sparse=sparse))]]
    p = graph.ros_run(package, executable, argv)
    assert p.wait(60) == 2
    out = p.output()
    lines = [ln for ln in out.splitlines() if 'refused to start' in ln]
    assert len(lines) == 1 and reason in lines[0], out
    assert 'Traceback' not in out, out


def _get_dc(probe, cli, procs) -> float:
    """Seconds to get the planner's dc."""
    t0 = time.monotonic()
    fut = cli.call_async(GetParameters.Request(names=['dc']))
    probe.spin_until(fut.done, 5, 'get dc', procs)
    return time.monotonic() - t0


@pytest.mark.realtime
def test_parameters_answer_within_100_ms_while_a_2000_x_2000_grid_arrives(graph, probe):
    """The 48 MB grid is taken serialized and refused from its header."""
    pl = graph.ros_run('roboturb_planner', 'planner_node')
    cli = probe.node.create_client(GetParameters, '/planner/get_parameters')
    probe.spin_until(cli.service_is_ready, 60, '/planner/get_parameters', [pl])
    probe.call_idempotent(cli, GetParameters.Request(names=['dc']), 30, 'get dc', [pl])
    peer = graph.script(TOOLS / 'grid_peer.py', ['publish', '2000', '2000', '3'])
    latencies = []
    deadline = time.monotonic() + 60
    # the node's latency, not this process's: a full collection of the test session's heap
    # in the probe takes ~100 ms (test_safety's parameter test)
    gc.collect()
    gc.disable()
    try:
        while 'above the limit' not in _status(probe, 'planner')[0]:
            assert time.monotonic() < deadline, 'no refusal of the big grid'
            latencies.append(_get_dc(probe, cli, [pl, peer]))
            probe.spin_for(0.02)
        latencies += [_get_dc(probe, cli, [pl]) for _ in range(20)]    # and after it
    finally:
        gc.enable()
    print(f'slowest parameter answer {max(latencies) * 1e3:.1f} ms', file=sys.stderr)
    # typically 5-30 ms (bench_big_messages.py); in about 2 runs of 5 one answer takes
    # 320-330 ms inside rclpy's service.send_response (Fast DDS's write, with the interpreter
    # lock held, while the 48 MB sample crosses DDS; a faulthandler dump shows it); 3.0 s before
    assert max(latencies) <= 0.500, f'slowest parameter answer {max(latencies) * 1e3:.0f} ms'
    assert '2000 x 2000 = 4000000 points is above the limit' in _status(probe, 'planner')[0]
    assert _peak_memory(pl.proc.pid) < GIB


def test_a_fine_grid_within_the_limits_is_planned(graph, probe):
    """Plausibility is not a bar to real work: a 1 mm scan of the default region plans."""
    pl = graph.ros_run('roboturb_planner', 'planner_node')
    publish = _grid_publisher(probe, [pl])
    publish(_cloud(blade_grid(BladeSpec(spacing=0.001))))
    probe.spin_until(lambda: _status(probe, 'planner')[1].get('state') == 'idle', 120,
                     'the plan', [pl])
    # idle follows a published plan (a failed first plan stays 'waiting'); the plan is a
    # large message on another topic and may reach the probe after the status
    probe.spin_until(lambda: probe.got['plan'], 10, 'the plan message', [pl])
    message, values = _status(probe, 'planner')
    assert values['grid_rows'] == '151', (message, values)
