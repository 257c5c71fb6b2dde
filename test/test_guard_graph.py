"""Safe on every path a ROS user takes (ARCHITECTURE.md v3): the launch file's graph with its
installed configuration avoids the default scene's walls, the driver's guard refuses what would
hit them and stops the arm near one, and bad start-up parameters end in one line of reason.
Separate processes over real DDS; distances by an independent forward kinematics of the URDF.
"""

import ast
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from roboturb_description.model import park_configuration, roboturb_model
from roboturb_description.scene import load_scene
from roboturb_description.urdf import urdf_chain, urdf_from_model
from roboturb_description.volumes import watched_points
from roboturb_msgs_py import (
    JOINT_NAMES,
    JointTrajectoryArrays,
    arrays_to_trajectory,
    trajectory_to_arrays,
)
from roboturb_msgs_py.plan import plan_to_cloud
from roboturb_msgs_py.processes import find_executable
from roboturb_msgs_py.qos import joint_states_qos, latched_qos
from roboturb_sim.driver import DriverSettings

KIN = roboturb_model()
Q0 = np.array(park_configuration(KIN))          # where the driver starts
SCENE = load_scene(None)
TOLERANCE = DriverSettings().guard_tolerance      # the guard's allowance below distmin
URDF = urdf_from_model(KIN)


def _share(package: str) -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package))


def _launch_graph():
    """The node table of the installed launch file (it needs launch_ros to run)."""
    text = (_share('roboturb_bringup') / 'launch' / 'roboturb.launch.py').read_text()
    for node in ast.parse(text).body:
        if isinstance(node, ast.Assign) and node.targets[0].id == 'GRAPH':
            return ast.literal_eval(node.value)
    raise AssertionError('no GRAPH in the launch file')


def _distances(q: np.ndarray, scene=SCENE) -> np.ndarray:
    """(N, P, W) clearances of every watched point (the monitored points; the link capsules the
    scene names, segments in a scene with a mesh) to every wall, URDF kinematics,
    roboturb_description.distance."""
    from roboturb_description.distance import clearance
    watched = watched_points(scene, KIN)
    out = np.empty((len(q), len(watched), len(scene.obstacles)))
    for k, m in enumerate(watched):
        T = urdf_chain(URDF, m.link)(q)
        A = (T @ np.r_[m.xyz, 1.0])[:, :3]
        B = (T @ np.r_[m.end_b, 1.0])[:, :3]
        for j, w in enumerate(scene.obstacles):
            out[:, k, j] = clearance(A, B, m.radius, w).distance
    return out


def _set(probe, node, name, value, procs):
    if isinstance(value, str):
        pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
    elif isinstance(value, bool):
        pv = ParameterValue(type=ParameterType.PARAMETER_BOOL, bool_value=value)
    else:
        pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=float(value))
    cli = probe.node.create_client(SetParameters, f'/{node}/set_parameters')
    request = SetParameters.Request(parameters=[Parameter(name=name, value=pv)])
    return probe.call_idempotent(cli, request, 60, f'setting {node}.{name}', procs).results[0]


def _joint_states(probe):
    out = []
    qos = joint_states_qos()
    qos.depth = 2000
    probe.node.create_subscription(JointState, '/joint_states', lambda m: out.append(
        (time.monotonic(), np.array(m.position), np.array(m.velocity))), qos)
    return out


def _diag(probe, node, key):
    for a in reversed(probe.got['diag']):
        for s in a.status:
            if s.name.lstrip('/') == node:
                for kv in s.values:
                    if kv.key == key:
                        return kv.value
    return None


def test_the_launch_graph_avoids_the_default_scene_and_the_guard_refuses_the_free_layer(
        graph, probe):
    procs = []
    for package, executable, name, config in _launch_graph():
        params = _share(package) / 'config' / config
        procs.append(graph.ros_run(package, executable, ['--ros-args', '--params-file',
                                                         str(params)], name=name))
    js = _joint_states(probe)
    probe.spin_until(lambda: probe.got['traj'], 240, 'the layer-1 preview', procs)
    traj = trajectory_to_arrays(probe.got['traj'][-1], JOINT_NAMES)
    d = _distances(traj.positions)
    # every monitored point at least distmin from every wall (the IK's closure tolerance)
    assert d.min() >= SCENE.distmin - 1e-6, d.min()
    # the IK reports once a second: a solve that ends sooner is published before its report
    probe.spin_until(lambda: _diag(probe, 'ik', 'scene'), 10, 'the IK\'s diagnostics', procs)
    scene = _diag(probe, 'ik', 'scene')
    assert 'config/scene.yaml (sha256' in scene and SCENE.digest in scene
    probe.spin_until(lambda: (_diag(probe, 'joint_driver', 'guard') or '').startswith(
        'guard on'), 30, 'the driver guarding the same scene', procs)
    assert SCENE.digest in _diag(probe, 'joint_driver', 'scene')
    # the free mode is an explicit choice; its layer passes through the band
    probe.got['traj'].clear()
    assert _set(probe, 'ik', 'scene_file', 'none', procs).successful
    solve = probe.node.create_client(Trigger, '/ik/solve')
    probe.spin_until(solve.service_is_ready, 30, '/ik/solve', procs)
    probe.spin_until(solve.call_async(Trigger.Request()).done, 120, 'the free solve', procs)
    probe.spin_until(lambda: probe.got['traj'], 60, 'the free-mode preview', procs)
    free = trajectory_to_arrays(probe.got['traj'][-1], JOINT_NAMES)
    d_free = _distances(free.positions)
    band = [w.name for w in SCENE.obstacles].index('band')
    assert d_free[:, :, band].min() < 0.0                      # through the wall
    assert 'no obstacles' in _diag(probe, 'ik', 'scene')
    # sent straight to the driver: refused with the first violating time, point and wall
    probe.spin_until(lambda: len(js) > 20, 30, 'joint_states', procs)
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    msg = probe.got['traj'][-1]
    msg.header.stamp.sec, msg.header.stamp.nanosec = 0, 0
    probe.got['diag'].clear()
    start = len(js)
    cmd.publish(msg)
    probe.spin_until(lambda: 'rejected' in (_diag(probe, 'joint_driver', 'last_error') or ''),
                     60, 'the refusal', procs)
    reason = _diag(probe, 'joint_driver', 'last_error')
    assert ' mm from ' in reason and 'at t = ' in reason, reason
    t_said = float(reason.split('at t = ')[1].split(' s')[0])
    point, wall = reason.split('rejected: ')[1].split(' at ')[0], reason.split(' mm from ')[1]
    wall = wall.split(' ')[0]
    # the driver's first violation lies before or at the first violating point of the layer
    # (it checks between the points too), after the last point clear by distmin
    inside = np.flatnonzero((d_free < SCENE.distmin - TOLERANCE).any(axis=(1, 2)))
    assert inside.size and t_said <= free.t[inside[0]] + 1e-6
    assert inside[0] == 0 or t_said > free.t[inside[0] - 1] - 1e-6
    k = inside[0]
    names = [m.name for m in watched_points(SCENE, KIN)]
    walls = [w.name for w in SCENE.obstacles]
    assert d_free[k, names.index(point), walls.index(wall)] < SCENE.distmin
    probe.spin_for(5.0)
    moved = np.array([v for _, _, v in js[start:]])
    pos = np.array([p for _, p, _ in js[start:]])
    assert len(moved) > 100 and np.abs(moved).max() < 1e-9
    assert np.abs(pos - pos[0]).max() < 1e-9


def _scene_file(path: Path, wall_y: float) -> Path:
    path.write_text(f'distmin: 0.03\nplanes:\n  - {{name: moved_wall, point: [0.0, {wall_y}, '
                    '0.0], normal: [0.0, -1.0, 0.0]}\nmonitored:\n  - {name: elbow, link: arm, '
                    'xyz: [0.15, 0.0, 0.0]}\n')
    return path


def test_a_wall_moved_into_the_running_arm_s_path_is_a_protective_stop(graph, probe, tmp_path):
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node',
                        ['--ros-args', '-p', 'scene_file:=none'])
    js = _joint_states(probe)
    probe.spin_until(lambda: len(js) > 5, 60, 'joint_states', [drv])
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    goal = Q0.copy()
    goal[0] = 0.5                                  # the rail carries the elbow along +y
    z = np.zeros((1, 7))
    cmd.publish(arrays_to_trajectory(JointTrajectoryArrays(JOINT_NAMES, [4.0], goal[None], z, z),
                                     Header()))
    probe.spin_until(lambda: js[-1][1][0] > 0.27, 30, 'the motion', [drv])
    wall = _scene_file(tmp_path / 'wall.yaml', 0.35)
    assert _set(probe, 'joint_driver', 'scene_file', str(wall), [drv]).successful
    probe.spin_until(lambda: (_diag(probe, 'joint_driver', 'state') == 'fault'), 30,
                     'the protective stop', [drv])
    probe.spin_for(1.0)
    message = _diag(probe, 'joint_driver', 'last_error')
    assert 'protective stop: elbow' in message and 'moved_wall' in message, message
    q_stop = js[-1][1]
    d = _distances(q_stop[None], load_scene(wall))[0, 0, 0]
    # at most one control period (1 ms at <= 0.15 m/s) and the encoder count past the margin
    assert 0.015 - 3e-4 < d < 0.015, d
    later = [p for _, p, _ in js[-50:]]
    assert np.abs(np.array(later) - q_stop).max() < 1e-9           # held by the brakes


@pytest.mark.parametrize('exe, args, reason', [
    (('roboturb_sim', 'joint_driver_node'), ['control_mode:=hybrid'], 'needs surface:=true'),
    # the IK's start posture has the torch tip 4.9 mm inside the default blade
    (('roboturb_sim', 'joint_driver_node'), ['surface:=true', 'surface_shape:=blade',
                                             'initial_positions:=[0.2, 0.0, -0.85, 1.235, 0.0, '
                                             '0.0, -0.385]'], 'inside the contact surface'),
    (('roboturb_sim', 'joint_driver_node'), ['kp:=1000000.0'], 'cannot hold the arm'),
    (('roboturb_ik', 'ik_node'), ['scene_file:=/nonexistent.yaml'], 'cannot be read'),
    (('roboturb_planner', 'planner_node'), ['delta:=0.009'], 'must be smaller than dc'),
])
def test_a_bad_start_up_parameter_is_one_line_of_reason_and_exit_status_2(graph, exe, args,
                                                                          reason):
    argv = [find_executable(*exe), '--ros-args']
    for a in args:
        argv += ['-p', a]
    p = subprocess.run(argv, env=graph.env, capture_output=True, text=True, timeout=120)
    out = p.stdout + p.stderr
    assert p.returncode == 2, out
    assert 'Traceback' not in out and reason in out, out
    lines = [line for line in p.stderr.splitlines() if 'refused to start' in line]
    assert len(lines) == 1 and reason in lines[0]


def test_a_plan_in_another_frame_is_refused_by_the_ik(graph, probe):
    from roboturb_msgs_py.layout import PLAN_DTYPE
    ik = graph.ros_run('roboturb_ik', 'ik_node', ['--ros-args', '-p', "output_dir:=''", '-p',
                                                   'layers:=[1]', '-p', 'scene_file:=none'])
    pub = probe.node.create_publisher(PointCloud2, '/roboturb/plan', latched_qos())
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 60, 'the IK subscription', [ik])
    plan = np.zeros(10, PLAN_DTYPE)
    plan['layer'], plan['nz'], plan['tx'], plan['x'] = 1, -1.0, 1.0, 0.3
    plan['t'] = np.arange(10.0)
    probe.got['diag'].clear()
    pub.publish(plan_to_cloud(plan, Header(frame_id='map')))
    probe.spin_until(lambda: any("'map'" in m and 'roboturb_base' in m
                                 for m in probe.diag_text('ik')), 60, 'the refusal', [ik])
    probe.spin_for(1.0)
    assert ik.alive() and not probe.got['traj']


def test_an_idle_driver_holds_through_unsafe_settings_and_names_every_refusal(graph, probe):
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node')
    js = _joint_states(probe)
    probe.spin_until(lambda: len(js) > 5, 60, 'joint_states', [drv])
    q_start = js[-1][1]
    for name, value, reason in (('kp', 1e6, 'cannot hold the arm'),
                                ('controller', 'eq_3_20', 'cannot hold the arm'),
                                ('kd', 1e4, 'cannot hold the arm'),
                                ('kp', 0.0, 'cannot hold the arm')):
        r = _set(probe, 'joint_driver', name, value, [drv])
        assert not r.successful and reason in r.reason, (name, r.reason)
    assert _set(probe, 'joint_driver', 'controller_mass_error', -0.9, [drv]).successful
    probe.spin_for(3.0)
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    z = np.zeros((1, 7))
    probe.got['diag'].clear()
    cmd.publish(arrays_to_trajectory(JointTrajectoryArrays(
        JOINT_NAMES, [3.0], (Q0 + np.array([0.05, 0, 0.05, 0, 0, 0, 0]))[None], z, z),
        Header()))
    probe.spin_until(lambda: 'does not hold the arm at rest' in (
        _diag(probe, 'joint_driver', 'last_error') or ''), 30, 'the refusal', [drv])
    # an empty joint_names is refused naming the field
    probe.got['diag'].clear()
    cmd.publish(JointTrajectory(joint_names=[], points=arrays_to_trajectory(
        JointTrajectoryArrays(JOINT_NAMES, [3.0], Q0[None], z, z), Header()).points))
    probe.spin_until(lambda: 'joint_names is empty' in (
        _diag(probe, 'joint_driver', 'last_error') or ''), 30, 'the refusal', [drv])
    probe.spin_for(2.0)
    q = np.array([p for _, p, _ in js])
    assert np.abs(q - q_start).max() < 1e-4 and drv.alive()
    start = Trigger.Request()
    cli = probe.node.create_client(Trigger, '/joint_driver/start')
    probe.spin_until(cli.service_is_ready, 30, 'start', [drv])
    fut = cli.call_async(start)
    probe.spin_until(fut.done, 10, 'start', [drv])
