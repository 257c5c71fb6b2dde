"""The joint driver in contact over real DDS: hybrid force control on a simulated surface, the
wrist sensor on /roboturb/wrench (frame torch_tip: a push into the surface is a negative z
force), and a mode change refused while executing."""

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from roboturb_description.model import roboturb_model as kinematics
from roboturb_msgs_py import JOINT_NAMES
from roboturb_msgs_py.qos import joint_states_qos
from roboturb_msgs_py.wrench import wrench_arrays
from roboturb_sim.driver import DriverSettings
from roboturb_sim.dynamics import roboturb_dynamics
from roboturb_sim.operational import link_frames, tool_position

KIN = kinematics()
Q0 = np.array(KIN.data['park'], float)             # where the driver starts


def _surface_args(offset: float) -> list[str]:
    plant = roboturb_dynamics()
    tip = tool_position(plant, Q0, KIN.T_tool[:3, 3])
    R, _ = link_frames(plant, Q0)
    z = R[-1] @ KIN.T_tool[:3, :3] @ np.array([0.0, 0.0, 1.0])
    point = tip + offset * z

    def vec(v):
        return '[' + ', '.join(f'{x:.9f}' for x in v) + ']'

    return ['--ros-args', '-p', 'surface:=true', '-p', 'control_mode:=hybrid',
            '-p', f'surface_point:={vec(point)}', '-p', f'surface_normal:={vec(-z)}']


def _command_hold(probe, drv, seconds):
    """Send the driver a trajectory that stays at the initial posture for ``seconds``."""
    cmd = probe.node.create_publisher(JointTrajectory, '/joint_driver/joint_trajectory', 10)
    probe.spin_until(lambda: cmd.get_subscription_count() > 0, 30, 'the driver subscription',
                     [drv])
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    msg.points = [JointTrajectoryPoint(positions=Q0.tolist(),
                                       time_from_start=Duration(sec=seconds))]
    cmd.publish(msg)


def test_hybrid_driver_presses_with_the_setpoint_and_publishes_the_wrench(graph, probe):
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node', _surface_args(0.0005))
    got = []
    probe.node.create_subscription(WrenchStamped, 'roboturb/wrench', got.append,
                                   joint_states_qos())
    probe.spin_until(lambda: len(got) > 20, 60, 'wrench messages', [drv])
    assert np.abs(wrench_arrays(got[-1])[0]).max() < 0.5       # idle: holds, no contact
    _command_hold(probe, drv, 60)
    start = len(got)
    probe.spin_until(lambda: len(got) > start + 300, 60, 'wrench messages', [drv])
    f = np.array([wrench_arrays(m)[0] for m in got[-100:]])
    assert got[-1].header.frame_id == 'torch_tip'
    # 5 N into the surface: the surface pushes back along -z of the torch; at rest no mean
    # tangential force (its 100-sample mean: sigma 0.010 N over 80 in-process runs). What is
    # left is noise: the gauges' (0.05 N a gauge: 0.071 N rms on each tangential axis) and the
    # friction the force loop's own noise makes as the tip jitters below the slip speed
    # (0.12-0.15 N rms in all; the largest of 100 samples 0.36-0.50 N, so a 0.5 N bound on it
    # failed about one run in twenty); the friction never exceeds the cone mu F_n
    assert abs(f[:, 2].mean() + 5.0) < 0.1
    tangential = f[:, :2]
    assert np.abs(tangential.mean(axis=0)).max() < 0.05
    assert np.sqrt((tangential ** 2).mean()) < 0.2
    s = DriverSettings()
    gauge_rms = s.sensor_noise * np.sqrt(2.0)          # C has two unit bars on each axis
    assert np.abs(tangential).max() < s.surface_friction * 5.0 + 5 * gauge_rms
    assert drv.alive()


def test_control_mode_changes_only_while_idle(graph, probe):
    drv = graph.ros_run('roboturb_sim', 'joint_driver_node', _surface_args(0.0005))
    cli = probe.node.create_client(SetParameters, '/joint_driver/set_parameters')

    def set_mode(mode):
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=mode)
        req = SetParameters.Request(parameters=[Parameter(name='control_mode', value=value)])
        return probe.call_idempotent(cli, req, 60, 'set control_mode', [drv]).results[0]

    r = set_mode('warp')
    assert not r.successful and "must be one of ['position', 'hybrid', 'impedance']" in r.reason
    _command_hold(probe, drv, 30)
    probe.spin_until(lambda: any(m.startswith('executing')
                                 for m in probe.diag_text('joint_driver')), 30, 'executing',
                     [drv])
    r = set_mode('position')
    assert not r.successful and 'not while a trajectory executes' in r.reason

