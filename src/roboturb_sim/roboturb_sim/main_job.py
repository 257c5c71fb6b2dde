"""The main job: the whole node graph reproduces the thesis's experiments (seed 001, §7).

Launches the four nodes as separate processes over DDS (the role of `ros2 launch`; the wheels
lack it) with their parameter files, in an isolated ROS_DOMAIN_ID unless one is given:
measurement -> plan (contour and all layers) -> IK of the contour and layer 1 without, then with
a collision plane placed so the elbow would reach it from the 7th bead -> the driver executes
the collision-aware layer 1 (``--time-scale`` faster than real time) while a recorder collects
/joint_states and /roboturb/tool_pose. Writes the report (CSV, .dat, PNG figures, summary.json)
to the output folder, replaced atomically at the end. Exits non-zero when a node dies.

    ros2 run roboturb_sim main_job [--out out] [--time-scale 10] [--domain N]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional

import numpy as np


def _share(package: str, rel: str) -> str:
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory(package), rel)


class JobFailed(RuntimeError):
    pass


def progress(pct: float, stage: str) -> None:
    print(f'[main_job] {pct:5.1f} %  {stage}', flush=True)


def run(out: Path, time_scale: float, domain: Optional[int], first_bead: int = 7) -> dict:
    import rclpy
    from rclpy.node import Node
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState, PointCloud2
    from std_srvs.srv import Trigger

    from roboturb_msgs_py import JOINT_NAMES, cloud_to_plan
    from roboturb_msgs_py.joint_state import joint_state_arrays
    from roboturb_msgs_py.names import (TOPIC_DIAGNOSTICS, TOPIC_JOINT_STATES, TOPIC_PLAN,
                                        TOPIC_TOOL_POSE)
    from roboturb_msgs_py.processes import DomainLease, NodeProcess, ros_env
    from roboturb_msgs_py.qos import diagnostics_qos, joint_states_qos, latched_qos

    stage_times: dict[str, float] = {}
    work = Path(tempfile.mkdtemp(prefix='.main_job.', dir=out.parent if out.parent.exists()
                                 else None))
    logs = work / 'logs'
    logs.mkdir(parents=True)
    lease = DomainLease() if domain is None else None
    domain_id = lease.__enter__().domain_id if lease else domain
    env = ros_env(domain_id)
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    procs: list[NodeProcess] = []

    def launch(package, exe, params_file, extra=()):
        args = ['--ros-args', '--params-file', _share(package, f'config/{params_file}'), *extra]
        p = NodeProcess.ros_run(package, exe, env, logs, args, echo=True)
        procs.append(p)
        return p

    def check_alive():
        for p in procs:
            if not p.alive():
                raise JobFailed(f'node {p.name} died (exit {p.proc.returncode}); log: '
                                f'{p.log_path}')

    rclpy.init()
    node = Node('main_job_recorder')
    try:
        state = {'plan': None, 'diag': {}, 'js': [], 'pose': []}
        node.create_subscription(PointCloud2, TOPIC_PLAN,
                                 lambda m: state.__setitem__('plan', m), latched_qos())
        node.create_subscription(DiagnosticArray, TOPIC_DIAGNOSTICS, lambda m: [
            state['diag'].__setitem__(s.name.lstrip('/'), s) for s in m.status],
            diagnostics_qos())
        node.create_subscription(JointState, TOPIC_JOINT_STATES, lambda m: state['js'].append(
            (time.monotonic(), joint_state_arrays(m, JOINT_NAMES)[0])), joint_states_qos())
        node.create_subscription(PoseStamped, TOPIC_TOOL_POSE, lambda m: state['pose'].append(
            (time.monotonic(), [m.pose.position.x, m.pose.position.y, m.pose.position.z])), 50)

        def spin_until(cond, timeout, what):
            deadline = time.monotonic() + timeout
            while not cond():
                check_alive()
                if time.monotonic() > deadline:
                    raise JobFailed(f'timed out after {timeout} s waiting for {what}')
                rclpy.spin_once(node, timeout_sec=0.05)

        def diag_msg(name):
            s = state['diag'].get(name)
            return s.message if s is not None else ''

        def diag_values(name):
            s = state['diag'].get(name)
            return {kv.key: kv.value for kv in s.values} if s is not None else {}

        t0 = time.monotonic()
        progress(0, f'launching surface_measurement, planner, ik (ROS_DOMAIN_ID={domain_id})')
        launch('roboturb_sim', 'surface_measurement_node', 'surface_measurement.yaml')
        launch('roboturb_planner', 'planner_node', 'planner.yaml')
        launch('roboturb_ik', 'ik_node', 'ik.yaml',
               ['-p', f'output_dir:={work / "ik_free"}'])
        progress(5, 'measuring and planning')
        spin_until(lambda: state['plan'] is not None, 300, '/roboturb/plan')
        plan = cloud_to_plan(state['plan'])
        stage_times['measure_and_plan_s'] = time.monotonic() - t0
        from roboturb_planner.planner import write_plan_csv
        write_plan_csv(work / 'plan.csv', plan)
        progress(30, f'plan received: {len(plan)} points, {int(plan["layer"].max())} layers; '
                     'IK without collision plane')
        t1 = time.monotonic()
        spin_until(lambda: (work / 'ik_free' / 'layer_1.csv').exists()
                   and 'published' in diag_msg('ik') or 'failed' in diag_msg('ik'), 300,
                   'the IK of the contour and layer 1')
        if 'failed' in diag_msg('ik'):
            raise JobFailed(f'IK failed: {diag_msg("ik")}')
        stage_times['ik_free_s'] = time.monotonic() - t1
        # the collision plane: normal along -x, placed so the elbow would reach it at bead 7
        from roboturb_ik.joint_files import read_csv
        from roboturb_ik.roboturb import RoboturbIK
        free = read_csv(work / 'ik_free' / 'layer_1.csv')
        q_free = np.column_stack([free[f'q_{k}'] for k in range(1, 8)])
        ik = RoboturbIK()
        elbow = np.array([ik.elbow_point(q) for q in q_free])
        rows = plan[plan['layer'] == 1]
        plane, first = choose_plane(ik, plan, rows, elbow, first_bead)
        progress(40, f'IK with the collision plane through {np.round(plane.point, 4).tolist()}, '
                     f'normal {plane.normal.tolist()} (elbow reaches it at bead {first})')
        t2 = time.monotonic()
        cli = node.create_client(SetParameters, '/ik/set_parameters')
        spin_until(lambda: cli.service_is_ready(), 30, '/ik/set_parameters')

        def dbl_array(name, v):
            return Parameter(name=name, value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY, double_array_value=list(v)))
        req = SetParameters.Request(parameters=[
            Parameter(name='collision_enabled', value=ParameterValue(
                type=ParameterType.PARAMETER_BOOL, bool_value=True)),
            dbl_array('collision_plane_point', plane.point),
            dbl_array('collision_plane_normal', plane.normal),
            Parameter(name='output_dir', value=ParameterValue(
                type=ParameterType.PARAMETER_STRING, string_value=str(work / 'ik_collision')))])
        fut = cli.call_async(req)
        spin_until(fut.done, 30, 'setting the ik parameters')
        bad = [r.reason for r in fut.result().results if not r.successful]
        if bad:
            raise JobFailed(f'ik rejected the parameters: {bad}')
        solve = node.create_client(Trigger, '/ik/solve')
        spin_until(lambda: solve.service_is_ready(), 30, '/ik/solve')
        fut = solve.call_async(Trigger.Request())
        spin_until(fut.done, 300, 'the IK with the collision plane')
        if not fut.result().success:
            raise JobFailed(f'IK with collision failed: {fut.result().message}')
        stage_times['ik_collision_s'] = time.monotonic() - t2
        ik_fig = diag_values('ik')
        coll = read_csv(work / 'ik_collision' / 'layer_1.csv')
        duration = float(coll['t'][-1])
        progress(55, f'executing layer 1 ({duration:.0f} s of motion at time scale '
                     f'{time_scale:g})')
        t3 = time.monotonic()
        launch('roboturb_sim', 'joint_driver_node', 'joint_driver.yaml',
               ['-p', f'time_scale:={time_scale}'])
        spin_until(lambda: diag_msg('joint_driver').startswith('executing'), 120,
                   'the driver to start executing')
        exec_start = time.monotonic()
        sim_start = float(diag_values('joint_driver').get('sim_time_s', 0.0))
        last = -1.0
        wall_limit = 3.0 * duration / time_scale + 120.0
        while True:
            check_alive()
            rclpy.spin_once(node, timeout_sec=0.05)
            msg = diag_msg('joint_driver')
            done = float(diag_values('joint_driver').get('sim_time_s', sim_start)) - sim_start
            pct = 55 + 40 * min(done / duration, 1.0)
            if pct - last >= 5:
                progress(pct, f'executing layer 1: {min(done, duration):.0f} / '
                              f'{duration:.0f} s (real-time factor '
                              f'{diag_values("joint_driver").get("real_time_factor", "?")})')
                last = pct
            if msg.startswith('idle') or msg.startswith('fault'):
                break
            if time.monotonic() - exec_start > wall_limit:
                raise JobFailed(f'the driver did not finish the trajectory in {wall_limit:.0f} s')
        if msg.startswith('fault'):
            raise JobFailed(f'the driver faulted: {msg}')
        for _ in range(20):
            rclpy.spin_once(node, timeout_sec=0.05)
        stage_times['execute_s'] = time.monotonic() - t3
        drv = diag_values('joint_driver')
        progress(96, 'writing the report')
        summary = report(work, plan, plane, state, exec_start, time_scale, ik_fig, drv,
                         diag_values('planner'), stage_times)
        summary['stage_wall_s']['total_s'] = time.monotonic() - t0
        (work / 'summary.json').write_text(json.dumps(summary, indent=2, default=float))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for p in reversed(procs):
            p.stop()
        if lease:
            lease.__exit__()
    # replace the output folder atomically (rename; the old one removed afterwards)
    if out.exists():
        old = out.with_name(out.name + '.old')
        shutil.rmtree(old, ignore_errors=True)
        os.replace(out, old)
        os.replace(work, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(work, out)
    progress(100, f'done: {out}')
    return summary


def choose_plane(ik, plan, rows, elbow, first_bead: int):
    """A vertical collision plane (normal perpendicular to z) placed so that the free solution's
    elbow would come closer than Distmin from about the given bead (§7.3), and with which layer
    1 can be solved: the candidates (normals +-y, +-x; beads 7, 6, 8, 5, 9) are tried in turn
    with a local solve."""
    from roboturb_ik.plan_ik import plan_poses
    from roboturb_ik.roboturb import IKError, RoboturbIK, plane_for_bead
    poses, t = plan_poses(rows), rows['t'].astype(float)
    q0 = np.array(ik.model.data['initial'])
    tried = []
    for bead in (first_bead, first_bead - 1, first_bead + 1, first_bead - 2, first_bead + 2):
        for normal in ([0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]):
            try:
                plane = plane_for_bead(elbow, rows['bead'].astype(int), bead, normal, 0.03)
                RoboturbIK(plane=plane).solve(poses, t, q0, layer=1)
                return plane, bead
            except (ValueError, IKError) as e:
                tried.append(f'bead {bead}, normal {normal}: {e}')
    raise JobFailed('no collision plane found: ' + '; '.join(tried[:6]))


def report(work: Path, plan, plane, state, exec_start, time_scale, ik_fig, drv, planner_fig,
           stage_times) -> dict:
    from roboturb_ik.joint_files import read_csv, write_csv
    from roboturb_ik.roboturb import RoboturbIK
    from . import figures
    free = read_csv(work / 'ik_free' / 'layer_1.csv')
    coll = read_csv(work / 'ik_collision' / 'layer_1.csv')
    contour = read_csv(work / 'ik_free' / 'layer_0.csv')
    js = state['js']
    t_js = np.array([(t - exec_start) * time_scale for t, _ in js])  # approximate sim time
    q_js = np.array([q for _, q in js])
    ik = RoboturbIK()
    tool_exec = np.array([ik.tool_pose(q)[:3, 3] for q in q_js]) if len(q_js) else \
        np.zeros((0, 3))
    write_csv(work / 'executed.csv', {'t': t_js, 'q': q_js, 'tool': tool_exec})
    rows = plan[plan['layer'] == 1]
    planned = np.stack([rows['x'], rows['y'], rows['z']], axis=1).astype(float)
    from scipy.spatial import cKDTree
    dense = []
    for a, b in zip(planned[:-1], planned[1:]):
        dense.append(a + np.linspace(0, 1, 20, endpoint=False)[:, None] * (b - a))
    dense = np.vstack(dense + [planned[-1:]])
    # the executed layer: from the first sample within 1 mm of the planned start (before it the
    # driver brings the arm from its initial posture to the first point)
    near = np.flatnonzero(np.linalg.norm(tool_exec - planned[0], axis=1) < 1e-3) \
        if len(tool_exec) else np.zeros(0, int)
    on_path = np.zeros(len(tool_exec), dtype=bool)
    if near.size:
        on_path[near[0]:] = True
    dev = cKDTree(dense).query(tool_exec[on_path])[0] if on_path.any() else np.array([np.inf])
    mode = coll['mode']
    switch_rows = np.flatnonzero(np.diff(mode) > 0) + 1
    first_bead = int(rows['bead'][switch_rows[0]]) if switch_rows.size else None
    figures.write_all(work, plan, free, coll, t_js, tool_exec, plane)
    layers = int(plan['layer'].max())
    counts = {f'layer_{k}': int((plan['layer'] == k).sum()) for k in range(layers + 1)}
    closure = max(float(np.max(c[k])) for c in (free, coll, contour)
                  for k in ('closure_pos', 'closure_rot'))
    summary = {
        'points_per_layer': counts,
        'points_note': ('the thesis had 92 points for the contour and 2295 for layer 1 with '
                        'its own sampling; here the chord rule (delta = 0.1 mm, steps at most '
                        '10 mm) samples welds, returns (pilot arc), transits and dwells'),
        'layers': layers,
        'ik_points': {'contour': int(len(contour['t'])), 'layer_1': int(len(coll['t']))},
        'max_closure_error': closure,
        'min_elbow_distance_m': float(np.nanmin(coll['elbow_distance'])),
        'distmin_m': 0.03,
        'collision_plane': {'point': plane.point.tolist(), 'normal': plane.normal.tolist()},
        'collision_starts_at_bead': first_bead,
        'collision_points': int((mode == 1).sum()),
        'max_tool_tracking_error_m': float(dev.max()),
        'executed_samples': int(on_path.sum()),
        'driver_tracking_error_max': drv.get('tracking_error_max'),
        'driver_real_time_factor': drv.get('real_time_factor'),
        'joint_2_max_change_with_plane_rad': float(np.abs(coll['q_2'] - free['q_2']).max()),
        'planner': {k: planner_fig[k] for k in sorted(planner_fig)},
        'stage_wall_s': stage_times,
    }
    print_table(summary)
    return summary


def print_table(s: dict) -> None:
    rows = [('layers', s['layers']),
            *[(f'points {k}', v) for k, v in s['points_per_layer'].items()],
            ('max closure error', f'{s["max_closure_error"]:.2e}'),
            ('min elbow distance (m)', f'{s["min_elbow_distance_m"]:.6f}'),
            ('collision control from bead', s['collision_starts_at_bead']),
            ('max tool tracking error (m)', f'{s["max_tool_tracking_error_m"]:.2e}'),
            ('joint 2 change with plane (rad)', f'{s["joint_2_max_change_with_plane_rad"]:.2e}'),
            *[(f'wall {k}', f'{v:.1f}') for k, v in s['stage_wall_s'].items()]]
    w = max(len(r[0]) for r in rows)
    print('\n'.join(f'  {k:<{w}}  {v}' for k, v in rows), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--out', default='out', help='output folder (replaced atomically)')
    ap.add_argument('--time-scale', type=float, default=10.0,
                    help='simulated seconds per wall second for the execution')
    ap.add_argument('--domain', type=int, default=None, help='ROS_DOMAIN_ID (default: a free one)')
    a = ap.parse_args(argv)
    try:
        run(Path(a.out).resolve(), a.time_scale, a.domain)
    except JobFailed as e:
        print(f'[main_job] FAILED: {e}', file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        print('[main_job] interrupted', file=sys.stderr)
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
