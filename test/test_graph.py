"""The node graph as separate processes over Fast DDS, each test in its own ROS_DOMAIN_ID."""

import array
import json
import subprocess

import numpy as np
import pytest
from sensor_msgs.msg import JointState, PointCloud2, PointField
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

from roboturb_msgs_py import JOINT_NAMES, cloud_to_plan, trajectory_to_arrays
from roboturb_msgs_py.names import (
    TOPIC_JOINT_STATES,
    TOPIC_JOINT_TRAJECTORY,
    TOPIC_SURFACE_GRID,
)
from roboturb_msgs_py.processes import find_executable
from roboturb_msgs_py.qos import joint_states_qos, latched_qos


def test_measurement_planner_ik_over_dds_and_recovery(graph, probe, tmp_path):
    sm = graph.ros_run('roboturb_sim', 'surface_measurement_node')
    pl = graph.ros_run('roboturb_planner', 'planner_node')
    ik = graph.ros_run('roboturb_ik', 'ik_node',
                       ['--ros-args', '-p', f'output_dir:={tmp_path / "ik"}'])
    procs = [sm, pl, ik]
    probe.spin_until(lambda: probe.got['plan'] and probe.got['markers'], 240,
                     'the plan and its markers', procs)
    plan = cloud_to_plan(probe.got['plan'][-1])
    assert plan['layer'].max() >= 4 and (plan['layer'] == 0).sum() > 50
    ns = {m.ns for m in probe.got['markers'][-1].markers if m.ns}
    assert 'contour' in ns and 'layer_1' in ns
    probe.spin_until(lambda: probe.got['traj'], 240, 'the joint trajectory', procs)
    traj = trajectory_to_arrays(probe.got['traj'][-1], JOINT_NAMES)   # checks increasing times
    assert traj.names == JOINT_NAMES and len(traj.t) == int((plan['layer'] == 1).sum())
    # the plan's times, later where the IK slowed a stretch to the joint limits, never earlier
    t_plan = plan['t'][plan['layer'] == 1]
    assert traj.t[0] == pytest.approx(t_plan[0]) and np.all(np.diff(traj.t - t_plan) >= -1e-9)
    assert np.isfinite(traj.positions).all() and np.isfinite(traj.velocities).all()
    assert (tmp_path / 'ik' / 'layer_1_positions.dat').exists()
    # kill the IK node while the graph runs and start it again: it recovers the latched plan
    ik.stop()
    probe.got['traj'].clear()
    ik2 = graph.ros_run('roboturb_ik', 'ik_node',
                        ['--ros-args', '-p', f'output_dir:={tmp_path / "ik2"}'], name='ik_again')
    probe.spin_until(lambda: probe.got['traj'], 240, 'the trajectory after restart',
                     [sm, pl, ik2])
    assert len(probe.got['traj'][-1].points) == len(traj.t)
    # a failing solve (N_s "singular" under a tiny threshold): an error naming layer and
    # point on /diagnostics, nothing (partial) published, the node stays up
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger
    setp = probe.node.create_client(SetParameters, '/ik/set_parameters')
    res = probe.call_idempotent(setp, SetParameters.Request(parameters=[Parameter(
        name='cond_max', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                              double_value=10.0))]), 30, 'set cond_max', [ik2])
    assert res.results[0].successful
    for name, value, reason in (('ke_dt', 5.0, 'ke_dt'),
                                ('output_dir', '/proc/roboturb_not_writable', 'output_dir')):
        ptype = ParameterType.PARAMETER_DOUBLE if isinstance(value, float) else \
            ParameterType.PARAMETER_STRING
        pv = ParameterValue(type=ptype, double_value=value) if isinstance(value, float) else \
            ParameterValue(type=ptype, string_value=value)
        res = probe.call_idempotent(setp, SetParameters.Request(
            parameters=[Parameter(name=name, value=pv)]), 30, f'a bad {name}', [ik2]).results[0]
        assert not res.successful
        assert reason in res.reason, res.reason
    probe.got['traj'].clear()
    probe.got['diag'].clear()
    solve = probe.node.create_client(Trigger, '/ik/solve')
    probe.spin_until(solve.service_is_ready, 30, '/ik/solve')
    fut = solve.call_async(Trigger.Request())
    probe.spin_until(fut.done, 120, 'the failing solve', [ik2])
    assert not fut.result().success and 'N_s singular' in fut.result().message
    assert 'layer 0, point' in fut.result().message
    probe.spin_until(lambda: any('nothing published' in m for m in probe.diag_text('ik')), 30,
                     'the IK error on /diagnostics', [ik2])
    probe.spin_for(1.0)
    assert not probe.got['traj'] and ik2.alive()
    # a malformed grid published into the running graph: reported, the planner keeps running
    bad = PointCloud2(height=1, width=10, point_step=12, row_step=120, is_dense=True,
                      header=Header(frame_id='roboturb_base'),
                      fields=[PointField(name=n, offset=4 * k, datatype=PointField.FLOAT32,
                                         count=1) for k, n in enumerate('xyz')])
    bad.data = array.array('B', bytes(120))
    pub = probe.node.create_publisher(PointCloud2, TOPIC_SURFACE_GRID, latched_qos())
    probe.got['diag'].clear()
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 30, 'the planner subscription')
    pub.publish(bad)
    probe.spin_until(lambda: any('unorganized cloud' in m for m in probe.diag_text('planner')),
                     60, 'the planner to report the malformed grid', [pl])
    probe.spin_for(1.0)
    assert pl.alive()
    # each bad grid, one after the other: a clear error (or warning) and the planner survives

    from roboturb_msgs_py import grid_to_cloud
    from roboturb_sim.blade import blade_grid
    good = blade_grid()
    flat = good.copy()
    flat[..., 2] = flat[..., 2].mean()
    border = good.copy()
    border[0, 7] = np.nan
    folded = good.copy()
    folded[12, :, :2], folded[13, :, :2] = good[13, :, :2], good[12, :, :2]
    cases = [(border, 'roboturb_base', 'NaN on the grid border at rows 0, columns 7'),
             (good[:3, :3], 'roboturb_base', '3 x 3 points; at least 4 x 4'),
             (folded, 'roboturb_base', 'folded grid'),
             (flat, 'roboturb_base', 'the plan is empty'),
             (good, 'map', "the grid must be in 'roboturb_base'")]
    probe.got['plan'].clear()
    for grid, frame, text in cases:
        probe.got['diag'].clear()
        pub.publish(grid_to_cloud(grid, Header(frame_id=frame)))
        probe.spin_until(lambda: any(text in m for m in probe.diag_text('planner')), 60,
                         f'the planner to report: {text}', [pl])
    assert pl.alive()
    probe.spin_for(0.5)
    assert not probe.got['plan']          # no failed or empty plan replaced the latched one


@pytest.mark.realtime
def test_joint_states_at_100_hz(graph, probe):
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node')
    probe.spin_until(lambda: len(probe.got['js']) > 20, 60, '/joint_states', [drv])
    probe.got['js'].clear()
    probe.spin_for(10.0)
    rate = (len(probe.got['js']) - 1) / (probe.got['js'][-1] - probe.got['js'][0])
    assert abs(rate - 100.0) <= 5.0, rate


def test_driver_holds_still_until_commanded_and_default_qos_commands_it(graph, probe):
    positions = []
    probe.node.create_subscription(JointState, TOPIC_JOINT_STATES,
                                   lambda m: positions.append(np.array(m.position)),
                                   joint_states_qos())
    # a preview is latched before the driver starts: it must not move the arm

    from roboturb_description.model import park_configuration, roboturb_model
    from roboturb_msgs_py import JointTrajectoryArrays, arrays_to_trajectory
    q0 = np.array(park_configuration(roboturb_model()))
    goal = q0 + np.array([0.05, 0.0, 0.1, -0.1, 0.0, 0.0, 0.0])
    z = np.zeros((2, 7))
    traj = arrays_to_trajectory(JointTrajectoryArrays(JOINT_NAMES, [1.0, 2.0],
                                                      np.stack([goal, goal]), z, z), Header())
    preview = probe.node.create_publisher(JointTrajectory, TOPIC_JOINT_TRAJECTORY, latched_qos())
    preview.publish(traj)
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node')
    probe.spin_until(lambda: len(positions) > 10, 60, 'joint_states', [drv])
    probe.spin_for(5.0)
    held = np.array(positions)
    assert np.abs(held - held[0]).max() <= 1e-5, 'the driver moved without a command'
    np.testing.assert_allclose(held[0], q0, atol=1e-5)
    # the driver publishes the URDF as robot_state_publisher does (latched)
    from std_msgs.msg import String
    urdf = []
    probe.node.create_subscription(String, '/robot_description', urdf.append, latched_qos())
    probe.spin_until(lambda: urdf, 30, '/robot_description', [drv])
    assert '<robot name="roboturb">' in urdf[0].data and 'torch_tip' in urdf[0].data
    # a publisher with default QoS (reliable, volatile, depth 10) on the command topic moves it
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription')
    cmd.publish(traj)
    probe.spin_until(lambda: np.abs(positions[-1] - goal).max() < 1e-3, 30,
                     'the commanded motion', [drv])


def _check_the_bag(out):
    """out/roboturb.mcap: every topic with its schema, log times monotonic per channel, the
    executed joint states among the recorded ones, /tf equal to the URDF's kinematics,
    /joint_states without a gap over 60 ms."""
    from scipy.spatial import cKDTree
    from test_recording import TYPES, check_tf_against_the_urdf, read_bag

    from roboturb_ik.joint_files import read_csv
    bag = read_bag(out / 'roboturb.mcap')
    msgs = bag['messages']
    assert set(TYPES) <= set(msgs), sorted(set(TYPES) - set(msgs))
    for topic, type_name in TYPES.items():
        assert bag['schemas'][topic] == type_name
        times = [t for t, _ in msgs[topic]]
        assert times == sorted(times), topic
    recorded = np.array([m.position for _, m in msgs['/joint_states']])
    executed = read_csv(out / 'executed.csv')
    q = np.column_stack([executed[f'q_{k}'] for k in range(1, 8)])
    # 99 % of the executed samples in the bag, to the bit: they are the job's recorder's, and
    # each of two readers of a depth-10 writer (the contract's /joint_states QoS) misses what
    # the writer no longer holds when its process answers late (once beside another main job
    # on the 2 cores, the bag lacked some of the recorder's samples)
    found = cKDTree(recorded).query(q)[0] < 1e-8
    assert len(q) > 100 and found.mean() >= 0.99, (len(q), int((~found).sum()))
    assert len(msgs['/tf']) == len(msgs['/joint_states'])     # (closed between samples)
    assert check_tf_against_the_urdf(bag, 200) > 100
    # recording costs the driver nothing visible: its largest gap over the whole job, from the
    # first command on (the first joint trajectory: before it the arm is idle while the graph
    # starts; there, while the graph still matched the new driver, Fast DDS held its writer
    # for 330-665 ms once, and the driver's timer once waited 339 ms while the planner, the IK
    # and the figure workers started on the two cores), the switches into and out of contact
    # included, measured 28-32 ms here (contract: 30 ms; 66-231 ms while the first contact
    # tick loaded its kernel); the bound leaves room for a slower machine
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                       for _, m in msgs['/joint_states']])
    stamps = stamps[stamps >= 1e-9 * msgs['/roboturb/joint_trajectory'][0][0]]
    assert len(stamps) > 1000
    assert np.diff(stamps).max() < 0.060, f'joint_states gap {np.diff(stamps).max() * 1e3:.0f} ms'


@pytest.fixture(scope='module')
def default_job(tmp_path_factory):
    """The main job on its defaults (the channel with the contact passes, then the chapter-7
    stage), run once for the tests that read its report: (out folder, completed process)."""
    from roboturb_msgs_py.processes import DomainLease
    out = tmp_path_factory.mktemp('main_job') / 'out'
    exe = find_executable('roboturb_bringup', 'main_job')
    with DomainLease() as lease:
        r = subprocess.run([exe, '--out', str(out), '--time-scale', '10', '--domain',
                            str(lease.domain_id)], capture_output=True, text=True, timeout=1200)
    return out, r


@pytest.mark.realtime
def test_main_job_runs_to_completion_with_a_consistent_report(default_job):
    out, r = default_job
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert 'Traceback (most recent call last)' not in r.stdout + r.stderr   # any node's
    s = json.loads((out / 'summary.json').read_text())
    assert s['max_closure_error'] <= 1e-9
    assert s['min_elbow_distance_m'] >= s['distmin_m'] - 1e-6
    assert s['max_tool_tracking_error_m'] <= 1e-3
    assert s['collision_points'] > 0 and s['collision_starts_at_bead'] is not None
    assert s['executed_samples'] > 0.9 * 100 * 175 / 10      # 100 Hz over the whole layer
    assert s['joint_2_max_change_with_plane_rad'] < 1e-9
    # the planner's figures are numbers, not the diagnostics' strings
    as_text = [k for k, v in s['planner'].items() if isinstance(v, str)
               and k not in ('state', 'last_error', 'scene')]
    assert not as_text and s['planner']['plan_points'] == len(
        np.genfromtxt(out / 'plan.csv', delimiter=',', names=True)), as_text
    _check_the_bag(out)
    for name in ('plan.csv', 'executed.csv', 'elbow_distance.csv', 'summary.json',
                 'ik_free/layer_1_positions.dat', 'ik_free/layer_1_velocities.dat',
                 'ik_free/layer_1_accelerations.dat', 'ik_collision/layer_1.csv',
                 'ik_free/layer_0.csv'):
        assert (out / name).is_file(), name
    from PIL import Image

    from roboturb_bringup.figures import joint_figure_names
    thesis = joint_figure_names('contour', 8) + joint_figure_names('layer1', 14)
    assert len(set(thesis)) == 12 and thesis[0].startswith('fig_7_08_contour_positions')
    assert thesis[-1] == 'fig_7_19_layer1_accelerations_joints_5-7.png'
    for png in ('surfaces_boundary.png', 'layers_paths.png', 'activation.png', 'tool_path.png',
                'elbow_distance.png', 'link_clearance.png', *thesis):
        im = Image.open(out / png)
        assert im.size[0] > 300 and im.size[1] > 200
        assert len(np.unique(np.asarray(im.convert('L')))) > 20, f'{png} looks blank'
    from roboturb_msgs_py.figure_files import read_axes_labels, unlabelled
    faults = [f'{png.name}: {f}' for png in sorted(out.glob('*.png'))
              for f in unlabelled(read_axes_labels(png))]
    assert not faults, '\n'.join(faults)
    # the data behind the plots is the data in the CSVs
    from roboturb_ik.joint_files import read_csv
    plan = np.genfromtxt(out / 'plan.csv', delimiter=',', names=True)
    assert s['points_per_layer']['layer_1'] == int((plan['layer'] == 1).sum())
    coll = read_csv(out / 'ik_collision' / 'layer_1.csv')
    dat = np.loadtxt(out / 'ik_collision' / 'layer_1_positions.dat')
    np.testing.assert_allclose(dat, np.column_stack([coll[f'q_{k}'] for k in range(1, 8)]),
                               atol=1e-9)
    ed = read_csv(out / 'elbow_distance.csv')
    np.testing.assert_allclose(ed['collision'], coll['elbow_distance'], atol=1e-12)
    _check_channel(out, s)
    _check_contact(out, s['contact'])
    _check_torch_axis(out, s)


def _check_torch_axis(out, s):
    """The torch axis free (the 5-D task): joint 7 held on every solved layer, the tip and
    the axis on the plan by the URDF's forward kinematics, the roll used in the report with the
    6-D task's joint-7 travel beside it; no clearance gained (the torch is on joint 7's axis).
    """
    from roboturb_description.urdf import installed_urdf_path, urdf_chain
    from roboturb_ik.joint_files import read_csv
    a = s['torch_axis']
    assert a['torch_axis_free'] is True
    plan = np.genfromtxt(out / 'plan.csv', delimiter=',', names=True)
    fk = urdf_chain(installed_urdf_path().read_text(), 'torch_tip')
    for path, layer in (('layer_1', 1), ('contour', 0)):
        sol = read_csv(out / 'ik_collision' / f'layer_{layer}.csv')
        assert np.ptp(sol['q_7']) == 0.0, path
        rows = plan[plan['layer'] == layer]
        for i in range(0, len(rows), 25):
            T = fk(np.array([sol[f'q_{k}'][i] for k in range(1, 8)]))
            n = np.array([rows[k][i] for k in ('nx', 'ny', 'nz')])
            assert np.linalg.norm(T[:3, 3] - [rows[k][i] for k in 'xyz']) <= 1e-6
            assert np.linalg.norm(np.cross(T[:3, 2], n / np.linalg.norm(n))) <= 1e-5
        p = a[path]
        assert p['joint_7_travel_rad'] == 0.0 and p['joint_7_travel_6d_rad'] > 0.1, p
        assert p['roll_rad'][1] - p['roll_rad'][0] > 0.05, p
        assert abs(p['clearance_gain_m']) <= 1e-9, p


def _urdf_points(urdf: str, Q: np.ndarray, where: list) -> np.ndarray:
    """Points (N, P, 3) at joint values Q (N, 7) of (link, xyz) by the URDF alone (ElementTree
    and scipy, parsed once): the reference the solver's own distances are checked against."""
    from roboturb_description.urdf import urdf_chain
    out = np.empty((len(Q), len(where), 3))
    for k, (link, xyz) in enumerate(where):
        out[:, k] = (urdf_chain(urdf, link)(Q) @ np.r_[xyz, 1.0])[:, :3]
    return out


def _check_channel(out, s):
    """Issues 11 and 25: in the default channel scene (the curved next blade, a mesh; the band,
    a cylinder) every monitored point and every link capsule it names of the contour and of
    layer 1 keeps Distmin from both walls by the URDF's forward kinematics (and by coal in the
    report, also the executed motion: the IK keeps the execution margin for the driver's
    tracking), and collision control holds the arm at the band over at least 20 % of
    layer 1."""
    from roboturb_description.distance import clearance
    from roboturb_description.model import roboturb_model
    from roboturb_description.scene import load_scene
    from roboturb_description.urdf import installed_urdf_path
    from roboturb_description.volumes import arm_volumes
    from roboturb_ik.joint_files import read_csv
    scene = load_scene(s['scene_file'])
    assert {type(w).__name__: w.name for w in scene.obstacles} == {'Mesh': 'next_blade',
                                                                   'Cylinder': 'band'}
    urdf = installed_urdf_path().read_text()
    for layer in (0, 1):
        sol = read_csv(out / 'ik_collision' / f'layer_{layer}.csv')
        Q = np.column_stack([sol[f'q_{k}'] for k in range(1, 8)])[::3]
        P = _urdf_points(urdf, Q, [(m.link, m.xyz) for m in scene.monitored]).reshape(-1, 3)
        for w in scene.obstacles:
            d = clearance(P, P, 0.0, w).distance.min()
            assert d >= scene.distmin - 1e-6, (layer, w.name, d)
        # the link capsules the scene names: segments placed by the URDF, clearance by
        # roboturb_description.distance; and the report's coal figures
        caps = {c.name: c for c in arm_volumes(roboturb_model())}
        for name in scene.links:
            c = caps[name]
            A, B = (_urdf_points(urdf, Q, [(c.link, end)])[:, 0] for end in (c.a, c.b))
            for w in scene.obstacles:
                d = clearance(A, B, c.radius, w).distance.min()
                assert d >= scene.distmin - 1e-6, (layer, name, w.name, d)
    # which point was held, where: its shares add up to the layer's share under collision control
    for path in ('layer_1', 'contour'):
        held = sum(v['pct'] for walls in s['held_pct'][path].values() for v in walls.values())
        assert held == pytest.approx(s['collision_share_pct'][path], abs=1e-9), path
    lc = s['link_clearance_m']
    assert lc['coal_vs_own_max_difference_m'] <= 1e-6
    for name in scene.links:
        for path, bound in (('layer_1', 1e-6), ('contour', 1e-6), ('executed', 0.0)):
            assert min(lc[path][name].values()) >= scene.distmin - bound, (path, name)
        assert sol['closure_pos'].max() <= 1e-9 and sol['closure_rot'].max() <= 1e-9
    assert s['ik_keeps_m'] >= s['distmin_m']
    assert s['collision_share_pct']['layer_1'] >= 20.0, s['collision_share_pct']
    # smooth activation: the jump at activation a quarter of the abrupt switch's at most, on
    # the same layer, in the report (and the raw change across the switch likewise)
    j = s['activation_jump']
    assert j['abrupt'] > 0.1 and j['smooth'] <= 0.25 * j['abrupt'], j
    raw = j['raw_less_free_solution']
    assert raw['smooth'] <= 0.25 * raw['abrupt'], raw


def _check_contact(out, c):
    """The contact passes (issue 12): the true blade 0.5 mm beneath the scan; hybrid holds the
    setpoint in contact all along, position control loses the contact; the sensor's force is
    the surface's stiffness times the penetration found by forward kinematics."""
    k = c['settings']['stiffness']
    for name in ('contour_hybrid', 'layer1_hybrid'):
        p = c[name]
        assert abs(p['mean_force_error_pct']) < 5.0, (name, p)
        assert p['out_of_contact_s'] == 0.0 and p['fault'] == '', (name, p)
        assert abs(k * p['mean_penetration_m'] - p['mean_force_n']) < 0.05 * p['setpoint_n'], p
    pos = c['contour_position']
    assert pos['out_of_contact_pct'] > 50.0 and pos['mean_force_n'] < 1.0, pos
    from roboturb_ik.joint_files import read_csv
    rows = read_csv(out / 'contact.csv')
    hyb = rows['pass'] == c['csv_pass_index']['contour_hybrid']
    assert hyb.sum() > 100 and np.isfinite(rows['force_n'][hyb]).all()
    from PIL import Image
    for png in ('contact_force.png', 'contact_penetration.png'):
        im = Image.open(out / png)
        assert len(np.unique(np.asarray(im.convert('L')))) > 20, f'{png} looks blank'


@pytest.mark.realtime
def test_main_job_reproduces_the_chapter_7_experiment(default_job):
    """The default job's chapter-7 stage (seed 001 §7.2-7.3; its own job in chapter7/): 20 mm
    between paths, contour at 20 mm/s, layer 1 at 25 mm/s, one wall (data) watched at the
    elbow, the abrupt switch, the 6-D task. What could fail: the elbow keeps Distmin, joint 2
    does not change, the abrupt switch makes the rail's velocity jump (it reverses), the joint
    figures (Figs. 7.8-7.19) are drawn, every planned point is solved; and the channel's summary
    sets these beside the thesis's figures."""
    top, r = default_job
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    out = top / 'chapter7'
    s = json.loads((out / 'summary.json').read_text())
    assert s['config'] == 'chapter7' and 'contact' not in s and 'chapter7' not in s
    assert s['torch_axis']['torch_axis_free'] is False             # the thesis's 6-D task
    assert abs(s['torch_axis']['layer_1']['roll_rad'][0]) <= 1e-6
    assert s['collision_points'] > 0
    assert s['min_elbow_distance_m'] >= s['distmin_m'] - 1e-6
    assert s['joint_2_max_change_with_plane_rad'] < 1e-9
    assert s['max_closure_error'] <= 1e-9
    for path in ('layer_1', 'contour'):                            # the switch's jump
        before, farthest = s['rail_velocity_at_activation_m_s'][path]
        assert abs(farthest - before) > 0.01, (path, before, farthest)
    before, farthest = s['rail_velocity_at_activation_m_s']['contour']
    assert before > 0.0 > farthest, (before, farthest)             # reversed (Fig. 7.10)
    assert s['activation_jump']['abrupt'] > 0.05
    assert s['planner']['path_loops_cut'] > 0                      # §2.5 where loops form
    assert s['loops_cut_points'] >= s['planner']['path_loops_cut']  # from the plan markers
    for path in ('layer_1', 'contour'):
        # held, the rail moves at its free velocity plus the elbow's free approach over sigma
        # (first order in the self-motion between the free and the held solutions)
        rr = s['rail_reversal'][path]
        jump = abs(rr['rail_held_solved_m_s'][0] - rr['rail_before_m_s'])
        assert rr['largest_prediction_error_m_s'] <= 0.05 * jump + 1e-3, (path, rr)
    # the IK solved every point the planner wrote (plan.csv, read here on its own)
    plan = np.genfromtxt(out / 'plan.csv', delimiter=',', names=True)
    assert s['ik_points'] == {'contour': int((plan['layer'] == 0).sum()),
                              'layer_1': int((plan['layer'] == 1).sum())}, s['ik_points']
    from PIL import Image

    from roboturb_bringup.figures import joint_figure_names
    for png in joint_figure_names('contour', 8) + joint_figure_names('layer1', 14):
        assert len(np.unique(np.asarray(Image.open(out / png).convert('L')))) > 20, png
    for name in ('layer_1_positions.dat', 'layer_0_positions.dat', 'layer_1.csv'):
        assert (out / 'ik_collision' / name).is_file(), name
    for png in ('loops_cut.png', 'rail_reversal.png'):
        assert len(np.unique(np.asarray(Image.open(out / png).convert('L')))) > 20, png
    channel = json.loads((top / 'summary.json').read_text())
    # two jobs at once, each in the domain it leased: the chapter-7 job beside the channel's
    assert s['ros_domain_id'] != channel['ros_domain_id']
    (a0, a1), (b0, b1) = channel['wall_unix_s'], s['wall_unix_s']
    assert max(a0, b0) < min(a1, b1), (channel['wall_unix_s'], s['wall_unix_s'])
    beside = channel['chapter7']
    assert beside['points']['ours'] == s['ik_points']
    assert beside['rail_velocity_at_activation_m_s']['ours'] == s[
        'rail_velocity_at_activation_m_s']
    assert beside['loops_cut']['ours'] == s['planner']['path_loops_cut']
    assert beside['rail_reversal'] == s['rail_reversal']
    assert all(beside[k]['why'] for k in ('points', 'collision_starts_at_bead', 'loops_cut',
                                           'rail_velocity_at_activation_m_s',
                                           'joint_2_max_change_rad'))
