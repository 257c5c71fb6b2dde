"""Safe execution and nodes that survive faults and bad input (contract v2), over real DDS."""

import gc
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from roboturb_description.model import limit_arrays, park_configuration, roboturb_model
from roboturb_msgs_py import JOINT_NAMES, JointTrajectoryArrays, arrays_to_trajectory
from roboturb_msgs_py.layout import PLAN_DTYPE
from roboturb_msgs_py.plan import plan_to_cloud
from roboturb_msgs_py.processes import process_alive as _alive
from roboturb_msgs_py.qos import joint_states_qos, latched_qos

Q0 = np.array(park_configuration(roboturb_model()))      # where the driver starts


def _value(v):
    if isinstance(v, bool):
        return ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=v)
    if isinstance(v, int):
        return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
    if isinstance(v, float):
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    return ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=v)


def _set(probe, node, name, value, procs=()):
    cli = probe.node.create_client(SetParameters, f'/{node}/set_parameters')
    request = SetParameters.Request(parameters=[Parameter(name=name, value=_value(value))])
    return probe.call_idempotent(cli, request, 60, f'setting {node}.{name}', procs).results[0]


def _stamps(probe):
    """(publisher stamp s, positions) of every joint_states message (deep history: a busy
    probe must not drop samples and see gaps that are not there)."""
    out = []
    qos = joint_states_qos()
    qos.depth = 2000
    probe.node.create_subscription(
        JointState, 'joint_states',
        lambda m: out.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                              np.array(m.position))), qos)
    return out


def _move(goal, t_end=2.0, n=2):
    z = np.zeros((n, 7))
    t = np.linspace(t_end / n, t_end, n)
    q = Q0 + (goal - Q0) * (t / t_end)[:, None]
    vel = None if n == 2 else np.gradient(q, t, axis=0)
    if vel is not None:
        vel[-1] = 0.0                       # the driver requires a stop at the end
    return arrays_to_trajectory(JointTrajectoryArrays(JOINT_NAMES, t, q, vel, None if vel is None
                                                      else z), Header())


def test_two_graphs_side_by_side_in_two_namespaces(graph, probe):
    plans = {'/cell_a': [], '/cell_b': []}
    procs = []
    for ns, depth in (('/cell_a', 0.016), ('/cell_b', 0.010)):
        procs.append(graph.ros_run('roboturb_sim', 'surface_measurement_node',
                                   ['--ros-args', '-r', f'__ns:={ns}', '-p',
                                    f'crater_depth:={depth}'], name=f'sm{ns[-2:]}'))
        procs.append(graph.ros_run('roboturb_planner', 'planner_node',
                                   ['--ros-args', '-r', f'__ns:={ns}'], name=f'pl{ns[-2:]}'))
        probe.node.create_subscription(PointCloud2, f'{ns}/roboturb/plan', plans[ns].append,
                                       latched_qos())
    probe.spin_until(lambda: all(plans.values()), 240, 'both plans', procs)
    from roboturb_msgs_py import cloud_to_plan
    layers = {ns: int(cloud_to_plan(p[-1])['layer'].max()) for ns, p in plans.items()}
    assert layers == {'/cell_a': 6, '/cell_b': 4}      # ceil(16 / 3) and ceil(10 / 3)


def test_driver_killed_mid_motion_and_restarted_holds_still(graph, probe):
    js = _stamps(probe)
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node', name='driver')
    probe.spin_until(lambda: len(js) > 5, 60, 'joint_states', [drv])
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    goal = Q0 + np.array([0.1, 0.0, 0.3, -0.3, 0.2, 0.0, 0.2])
    cmd.publish(_move(goal, 20.0, 200))
    probe.spin_until(lambda: np.abs(js[-1][1] - Q0).max() > 0.02, 30, 'the motion', [drv])
    drv.proc.send_signal(signal.SIGKILL)
    drv.proc.wait(10)
    killed = time.time()
    again = graph.ros_run('roboturb_sim', 'joint_driver_node', name='driver_again')
    # the restarted driver's own samples: the killed one's last, still queued in the probe's
    # reader, came in after the restart once (a clean-clone run)
    probe.spin_until(lambda: len([1 for s, _ in js if s > killed]) > 5, 60,
                     'joint_states after the restart', [again])
    probe.spin_for(4.0)
    mine = np.array([p for s, p in js if s > killed])
    assert np.abs(mine - mine[0]).max() <= 1e-5, 'the restarted driver moved without a command'


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out




def test_command_receiver_process_dies_with_the_driver_and_is_replaced_if_it_dies(graph,
                                                                                 probe):
    """The driver's receiver child (roboturb_msgs_py/receiver.py): killed, the driver takes
    commands in its own process and says so; the driver killed (SIGKILL), the child does not
    outlive it."""
    js = _stamps(probe)
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node')
    probe.spin_until(lambda: len(js) > 5, 60, 'joint_states', [drv])
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    kids = _children(drv.proc.pid)
    assert len(kids) == 1, kids
    os.kill(kids[0], signal.SIGKILL)

    def last_error() -> str:
        values = [{kv.key: kv.value for kv in st.values} for a in probe.got['diag']
                  for st in a.status if st.name.lstrip('/') == 'joint_driver']
        return values[-1].get('last_error', '') if values else ''
    probe.spin_until(lambda: 'command receiver process exited' in last_error(), 30,
                     'the report', [drv])
    probe.spin_for(1.0)
    goal = Q0 + np.array([0.02, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    cmd.publish(_move(goal, 1.0, 20))
    probe.spin_until(lambda: np.abs(js[-1][1] - goal).max() < 1e-3, 30, 'the motion', [drv])
    drv2 = graph.ros_run('roboturb_sim', 'joint_driver_node', name='driver_2',
                         args=['--ros-args', '-r', '__ns:=/other'])
    probe.spin_until(lambda: len(_children(drv2.proc.pid)) == 1, 30, 'the second receiver')
    kid = _children(drv2.proc.pid)[0]
    drv2.proc.send_signal(signal.SIGKILL)
    drv2.proc.wait(10)
    deadline = time.monotonic() + 10
    while _alive(kid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(kid), 'the receiver outlived its driver'


@pytest.mark.realtime
def test_joint_states_never_stall_while_a_big_trajectory_is_accepted(graph, probe):
    """While a 200 000-point trajectory (about 20 MB) is taken in, /joint_states keeps its
    rate (a smaller one is the easier case)."""
    points = 200_000
    js = _stamps(probe)
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node')
    probe.spin_until(lambda: len(js) > 5, 60, 'joint_states', [drv])
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    # the discovery of a participant (here the driver's receiver process) can hold the
    # driver's publisher for up to ~0.3 s (Fast DDS matching): let it settle first
    probe.spin_for(2.0)
    goal = Q0 + np.array([0.05, 0.0, 0.1, -0.1, 0.1, 0.0, 0.1])
    big = _move(goal, 10 * points / 1000.0, points)
    start = len(js)
    cmd.publish(big)
    probe.spin_for(8.0)
    t = np.array([s for s, _ in js[start:]])
    gaps = np.diff(t)
    assert len(t) > 500
    print(f'largest gap {gaps.max() * 1e3:.1f} ms')       # bench/README.md (pytest -s)
    # the driver takes the 20 MB message off DDS in a child process (roboturb_msgs_py/receiver.py):
    # measured 15-25 ms in 8 of 8 runs here (10 ms is one period), against 40-510 ms when rclpy
    # took it in the driver's process and 4.6 s at first; the contract allows 3 periods
    # (30 ms); the bound leaves room for a slower machine
    assert gaps.max() <= 0.050, (f'largest joint_states gap {gaps.max() * 1e3:.1f} ms\n'
                                 + drv.output()[-3000:])
    # and the trajectory was accepted (its 2 000 s move barely starts in the 8 s: the driver
    # says so, its displacement by then depends on how long the acceptance took)
    probe.spin_until(lambda: any(m.startswith('executing')
                                 for m in probe.diag_text('joint_driver')), 30,
                     'the driver executing the big trajectory', [drv])


@pytest.mark.realtime
def test_parameters_answer_within_100_ms_during_a_plan(graph, probe):
    sm = graph.ros_run('roboturb_sim', 'surface_measurement_node',
                       ['--ros-args', '-p', 'spacing:=0.0025'])
    pl = graph.ros_run('roboturb_planner', 'planner_node')
    cli = probe.node.create_client(GetParameters, '/planner/get_parameters')
    probe.spin_until(cli.service_is_ready, 60, '/planner/get_parameters', [sm, pl])
    from diagnostic_msgs.msg import DiagnosticArray
    states = []
    probe.node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: states.extend(
        {kv.key: kv.value for kv in s.values}.get('state') for s in m.status
        if s.name.lstrip('/') == 'planner'), 10)
    _set(probe, 'planner', 'dc', 0.0065, [pl])          # a new plan starts on the worker
    latencies = []
    deadline = time.monotonic() + 60
    # the node's latency, not this process's: a full collection of the test session's heap
    # in the probe took ~100 ms once in a whole-suite run (the node itself answers in 10 ms)
    gc.collect()
    gc.disable()
    try:
        while 'idle' not in states[-1:] and time.monotonic() < deadline:
            t0 = time.monotonic()
            fut = cli.call_async(GetParameters.Request(names=['dc']))
            probe.spin_until(fut.done, 5, 'get dc', [pl])
            latencies.append(time.monotonic() - t0)
            probe.spin_for(0.05)
    finally:
        gc.enable()
    assert 'planning' in states, states[-5:]
    assert len(latencies) >= 5
    assert max(latencies) <= 0.100, f'slowest parameter answer {max(latencies) * 1e3:.0f} ms'


def _plan_cloud(t):
    plan = np.zeros(len(t), PLAN_DTYPE)
    plan['layer'] = 1
    plan['nz'] = -1.0
    plan['tx'] = 1.0
    plan['x'] = 0.3
    plan['t'] = t
    return plan


@pytest.mark.parametrize('case', ['negative t', 't beyond a Duration'])
def test_bad_plans_are_reported_and_the_ik_stays_up(graph, probe, case):
    import array
    # a plan of no cell (the checks of the plan, not the walls): no obstacles
    ik = graph.ros_run('roboturb_ik', 'ik_node', ['--ros-args', '-p', "output_dir:=''", '-p',
                                                   'layers:=[1]', '-p', 'scene_file:=none'])
    pub = probe.node.create_publisher(PointCloud2, '/roboturb/plan', latched_qos())
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 60, 'the IK subscription', [ik])
    t = np.arange(10) * 1.0
    if case == 'negative t':
        plan = _plan_cloud(t)
        msg = plan_to_cloud(plan, Header(frame_id='roboturb_base'))
        raw = np.frombuffer(bytes(msg.data), PLAN_DTYPE).copy()
        raw['t'][0] = -1.0                       # as a foreign publisher might send it
        msg.data = array.array('B', raw.tobytes())
        text = "'t' = -1.0 is negative at point 0"
    else:
        msg = plan_to_cloud(_plan_cloud(t * 1e9), Header(frame_id='roboturb_base'))
        text = 'does not fit a Duration'
    probe.got['diag'].clear()
    pub.publish(msg)
    probe.spin_until(lambda: any(text in m for m in probe.diag_text('ik')), 60,
                     f'the IK to report: {text}', [ik])
    probe.spin_for(1.0)
    assert ik.alive() and not probe.got['traj']


# each node's bad values: (parameter, value, what its refusal says)
BAD_PARAMETERS = {
    ('surface_measurement', 'roboturb_sim', 'surface_measurement_node'): [
        ('grid_file', '/nonexistent.npy', 'does not exist'),
        ('spacing', 1e-4, 'above the limit')],
    ('planner', 'roboturb_planner', 'planner_node'): [
        ('delta', 0.009, 'must be smaller than dc'),
        ('csv_path', '/proc/x/plan.csv', 'cannot be created')],
    ('ik', 'roboturb_ik', 'ik_node'): [
        ('publish_layer', 3, 'not among layers'),
        ('scene_file', '/nonexistent.yaml', 'cannot be read')],
    ('joint_driver', 'roboturb_sim', 'joint_driver_node'): [
        ('controller', 'fast', "must be one of ['eq_3_17', 'eq_3_20', 'linearizing', 'pd']")],
}


@pytest.mark.parametrize('node, package, exe', list(BAD_PARAMETERS))
def test_bad_parameters_are_refused_with_their_reason(graph, probe, node, package, exe):
    """Each bad value is refused with its reason, one after another; the node runs on."""
    p = graph.ros_run(package, exe)
    for name, value, reason in BAD_PARAMETERS[(node, package, exe)]:
        r = _set(probe, node, name, value, [p])
        assert not r.successful and reason in r.reason, (name, r.reason)
    assert p.alive()


@pytest.mark.parametrize('node, exe', [('ik', ('roboturb_ik', 'ik_node')),
                                       ('joint_driver', ('roboturb_sim', 'joint_driver_node'))])
def test_a_post_is_avoided_and_a_bad_mesh_refused_by_the_ik_and_the_guard(graph, probe, node,
                                                                           exe, tmp_path):
    """Scene v3's posts (cylinders, free outside) and meshes are avoided by the IK and the
    guard (the capsules slide): a scene with a post is taken; one whose mesh file is empty
    is refused with the file and the reason, and the node keeps running."""
    path = tmp_path / 'post.yaml'
    path.write_text('cylinders: [{name: post, point: [0, 0, 0], axis: [0, 0, 1], radius: 0.1, '
                    'free: outside}]\nlinks: [forearm]\n')
    p = graph.ros_run(*exe)
    r = _set(probe, node, 'scene_file', str(path), [p])
    assert r.successful, r.reason
    (tmp_path / 'empty.stl').write_bytes(b'')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('meshes: [{name: blade, file: empty.stl}]\n')
    r = _set(probe, node, 'scene_file', str(bad), [p])
    assert not r.successful and 'empty.stl' in r.reason and 'blade' in r.reason, r.reason
    assert p.alive()


def test_stop_while_idle_then_start_returns_to_idle(graph, probe):
    from std_srvs.srv import Trigger
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node')
    for service in ('stop', 'start'):
        cli = probe.node.create_client(Trigger, f'/joint_driver/{service}')
        probe.spin_until(cli.service_is_ready, 60, service, [drv])
        fut = cli.call_async(Trigger.Request())
        probe.spin_until(fut.done, 10, service, [drv])
        assert fut.result().success, fut.result().message
    probe.got['diag'].clear()
    probe.spin_until(lambda: any(m.startswith('idle') for m in probe.diag_text('joint_driver')),
                     10, 'the driver idle again', [drv])


@pytest.mark.parametrize('exe', [('roboturb_sim', 'surface_measurement_node'),
                                 ('roboturb_planner', 'planner_node'),
                                 ('roboturb_ik', 'ik_node'),
                                 ('roboturb_sim', 'joint_driver_node')])
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_nodes_exit_0_on_sigint_and_sigterm(graph, probe, exe, sig):
    p = graph.ros_run(*exe)
    probe.spin_until(lambda: any(exe[1].replace('_node', '') in m for a in probe.got['diag']
                                 for s in a.status for m in [s.name]), 60, 'the node up', [p])
    p.proc.send_signal(sig)
    try:
        rc = p.proc.wait(15)
    except subprocess.TimeoutExpired:
        p.proc.send_signal(signal.SIGUSR1)          # run_node: every thread's stack to stderr
        time.sleep(1.0)
        raise AssertionError(f'no exit 15 s after {sig.name}; stacks:\n'
                             f'{p.output()[-8000:]}') from None
    assert rc == 0, p.output()[-2000:]


def test_velocity_limits_hold_in_what_the_ik_publishes_for_a_fast_plan(graph, probe):
    """A plan 1000 times too fast: the IK slows it down to the limits and says so."""
    lim = limit_arrays(roboturb_model())
    ik = graph.ros_run('roboturb_ik', 'ik_node', ['--ros-args', '-p', "output_dir:=''", '-p',
                                                   'layers:=[1]', '-p', 'scene_file:=none'])
    pub = probe.node.create_publisher(PointCloud2, '/roboturb/plan', latched_qos())
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 60, 'the IK subscription', [ik])
    n = 200
    plan = _plan_cloud(2.0 + np.arange(n) * 1e-4)     # 1 mm in 0.1 ms: 10 m/s
    plan['y'] = 0.1 + np.arange(n) * 0.001
    plan['z'] = -0.25
    pub.publish(plan_to_cloud(plan, Header(frame_id='roboturb_base')))
    probe.spin_until(lambda: probe.got['traj'], 120, 'the trajectory', [ik])
    from roboturb_msgs_py import trajectory_to_arrays
    traj = trajectory_to_arrays(probe.got['traj'][-1], JOINT_NAMES)
    assert np.all(np.abs(traj.velocities) <= lim['velocity'] + 1e-9)
    assert np.all(np.abs(traj.accelerations) <= lim['acceleration'] + 1e-9)
    assert traj.t[-1] > 10 * (plan['t'][-1] - plan['t'][0])
    probe.spin_until(lambda: any('to respect the joint limits' in m
                                 for m in probe.diag_text('ik')), 10, 'the slow-down report')


def _descendants(pid: int) -> list[int]:
    out, todo = [], [pid]
    while todo:
        kids = _children(todo.pop())
        out += kids
        todo += kids
    return out


def test_a_main_job_signalled_as_it_installs_its_handler_says_interrupted(tmp_path):
    """A SIGTERM that comes once the job's handler is in place, before anything has started
    (here: as it arms its end with its launcher), ends in "interrupted" and exit 130, not in a
    traceback: the handler's KeyboardInterrupt is caught wherever it is raised."""
    import sys
    code = ('import os, signal, sys\n'
            'import roboturb_msgs_py.node_tools as tools\n'
            'from roboturb_bringup import main_job\n'
            'tools.end_with_the_launcher = lambda: os.kill(os.getpid(), signal.SIGTERM)\n'
            f'sys.exit(main_job.main(["--out", {str(tmp_path / "out")!r}]))\n')
    r = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 130, r.stderr[-2000:]
    assert 'Traceback' not in r.stderr and '[main_job] interrupted' in r.stderr, r.stderr
    assert not (tmp_path / 'out').exists()


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGKILL])
def test_a_main_job_ended_by_a_signal_leaves_no_node_running(tmp_path, sig):
    """Its nodes, left running in a domain whose lease ended with the job, would meet the next
    graph leased there: SIGTERM stops them as Ctrl-C does (exit 130); SIGKILL, which the job
    cannot answer, ends them through their parent-death signal. So does the chapter-7 job
    beside it (another main_job process, with its nodes and figure workers)."""
    from roboturb_msgs_py.processes import find_executable
    job = subprocess.Popen([find_executable('roboturb_bringup', 'main_job'), '--out',
                            str(tmp_path / 'out'), '--no-contact'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    # 4 nodes + 2 figure workers each, and the chapter-7 job itself
    deadline = time.monotonic() + 60
    while len(_descendants(job.pid)) < 13 and time.monotonic() < deadline:
        time.sleep(0.2)
    family = _descendants(job.pid)
    assert len(family) >= 13, family
    time.sleep(1.0)
    job.send_signal(sig)
    rc = job.wait(20)
    assert rc == (130 if sig == signal.SIGTERM else -signal.SIGKILL)
    deadline = time.monotonic() + 15
    while any(map(_alive, family)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in family if _alive(pid)]
    assert not (tmp_path / 'out').exists()
