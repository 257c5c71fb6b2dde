"""ik node: weld plan -> Roboturb joint trajectories (Davies method with virtual chains).

Subscribes /roboturb/plan (latched) and /joint_states; solves the layers named by ``layers``
(the contour and layer 1 by default); publishes the layer ``publish_layer`` on
/roboturb/joint_trajectory (latched), writes the Roboturb .dat files and CSVs to ``output_dir``,
publishes /roboturb/tool_pose by forward kinematics of /joint_states; ``~/solve`` re-solves.
Nothing partial is ever published: a layer that fails is reported on /diagnostics.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import numpy as np
from geometry_msgs.msg import Pose, PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from roboturb_msgs_py import (JOINT_NAMES, ContractError, JointTrajectoryArrays,
                              arrays_to_trajectory, cloud_to_plan)
from roboturb_msgs_py.joint_state import joint_state_arrays
from roboturb_msgs_py.names import (FRAME_BASE, NODE_IK, SERVICE_SOLVE, TOPIC_JOINT_STATES,
                                    TOPIC_JOINT_TRAJECTORY, TOPIC_PLAN, TOPIC_TOOL_POSE)
from roboturb_msgs_py.node_tools import (DiagnosticsReporter, ParamSpec, declare_parameters,
                                         run_node)
from roboturb_msgs_py.qos import joint_states_qos, latched_qos

from .closure import ClosureSettings
from .models import load_model
from .plan_ik import solve_layers, write_layer_files
from .roboturb import CollisionPlane, IKError, RoboturbIK, SolverSettings


def _nonzero3(v) -> Optional[str]:
    return None if np.linalg.norm(v) > 1e-9 else 'vector must be non-zero'


PARAMS = [
    ParamSpec('layers', [0, 1], 'plan layers to solve (0 = contour)', 0, 1000),
    ParamSpec('publish_layer', 1, 'layer published on /roboturb/joint_trajectory', 0, 1000),
    ParamSpec('output_dir', 'out/ik', 'folder for the .dat and CSV files ("" = none)'),
    ParamSpec('encoder_scaling', True, 'also write .dat files scaled to encoder counts'),
    ParamSpec('collision_enabled', False, 'use the collision plane (Fig. 7.7)'),
    ParamSpec('collision_plane_point', [0.2, 0.0, 0.0], 'a point of the collision plane, m',
              -10.0, 10.0, 3),
    ParamSpec('collision_plane_normal', [-1.0, 0.0, 0.0],
              'unit normal of the plane, towards the free side', -1.0, 1.0, 3, _nonzero3),
    ParamSpec('distmin', 0.03, 'elbow-plane distance that activates collision control, m',
              1e-4, 1.0),
    ParamSpec('ke_dt', 1.0, 'closure gain K_e times dt (1 = K_e = I/dt, eq. 6.16)', 1e-3, 1.999),
    ParamSpec('closure_tolerance', 1e-10, 'closure tolerance eps_f (Algorithm 2), m and rad',
              1e-15, 1e-3),
    ParamSpec('max_iterations', 10, 'iteration cap of Algorithm 2 per point', 1, 1000),
    ParamSpec('cond_max', 1e7, 'largest accepted condition number of N_s', 10.0, 1e15),
    ParamSpec('long_direction', [0.0, 1.0, 0.0],
              "the region's long direction: the rail follows the tool along it (eq. 7.1)",
              -1.0, 1.0, 3, _nonzero3),
    ParamSpec('initial_configuration', [float(v) for v in load_model('roboturb').data['initial']],
              'joint values each layer starts from (m, rad)', -10.0, 10.0, 7),
]


class IKNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_IK)
        self.params = declare_parameters(self, PARAMS)
        self.diag = DiagnosticsReporter(self)
        self.traj_pub = self.create_publisher(JointTrajectory, TOPIC_JOINT_TRAJECTORY,
                                              latched_qos())
        self.pose_pub = self.create_publisher(PoseStamped, TOPIC_TOOL_POSE, 10)
        self.create_subscription(PointCloud2, TOPIC_PLAN, self.on_plan, latched_qos())
        self.create_subscription(JointState, TOPIC_JOINT_STATES, self.on_joint_states,
                                 joint_states_qos())
        self.create_service(Trigger, SERVICE_SOLVE, self.on_solve)
        self.add_post_set_parameters_callback(self.on_params_set)
        self.plan: Optional[np.ndarray] = None
        self.fk = RoboturbIK()
        self.create_timer(1.0, self.diag.publish)
        self.diag.ok('waiting for a plan')

    def on_params_set(self, params) -> None:
        for p in params:
            self.params[p.name] = p.value

    def _solver(self) -> RoboturbIK:
        p = self.params
        settings = SolverSettings(
            closure=ClosureSettings(p['ke_dt'], p['closure_tolerance'], p['max_iterations']),
            distmin=p['distmin'], long_direction=np.array(p['long_direction']),
            cond_max=p['cond_max'])
        plane = (CollisionPlane(p['collision_plane_point'], p['collision_plane_normal'])
                 if p['collision_enabled'] else None)
        return RoboturbIK(settings=settings, plane=plane)

    def on_plan(self, msg: PointCloud2) -> None:
        try:
            self.plan = cloud_to_plan(msg)
        except ContractError as e:
            self.diag.error(f'/roboturb/plan rejected: {e}')
            return
        self.solve()

    def on_solve(self, request, response):
        if self.plan is None:
            response.success, response.message = False, 'no plan received yet'
            return response
        ok, message = self.solve()
        response.success, response.message = ok, message
        return response

    def solve(self) -> tuple[bool, str]:
        p = self.params
        layers = [int(v) for v in p['layers']]
        self.diag.ok(f'solving layers {layers}')
        t0 = time.perf_counter()
        try:
            sols = solve_layers(self._solver(), self.plan, layers,
                                np.array(p['initial_configuration'], dtype=float))
        except IKError as e:
            self.diag.error(f'IK failed, nothing published: {e}')
            return False, str(e)
        figures = {'solve_s': time.perf_counter() - t0}
        counts = self.fk.model.data.get('encoder_counts_per_unit') if p['encoder_scaling'] \
            else None
        for s in sols:
            r = s.result
            figures.update({f'layer_{s.layer}_points': len(r.t),
                            f'layer_{s.layer}_max_closure': r.max_closure,
                            f'layer_{s.layer}_max_cond': float(r.cond.max()),
                            f'layer_{s.layer}_collision_points': int((r.mode == 1).sum()),
                            f'layer_{s.layer}_switches': len(r.switches),
                            f'layer_{s.layer}_min_elbow_distance':
                                float(np.nanmin(r.elbow_distance)) if np.isfinite(
                                    r.elbow_distance).any() else float('nan')})
            if p['output_dir']:
                write_layer_files(Path(p['output_dir']), s, counts_per_unit=counts)
        chosen = [s for s in sols if s.layer == p['publish_layer']]
        if chosen:
            r = chosen[0].result
            traj = JointTrajectoryArrays(JOINT_NAMES, r.t, r.q, r.qd, r.qdd)
            self.traj_pub.publish(arrays_to_trajectory(traj, Header(frame_id=FRAME_BASE)))
            message = f'published layer {p["publish_layer"]} ({len(r.t)} points)'
        else:
            message = f'layer {p["publish_layer"]} not among the solved layers {layers}'
        self.diag.ok(message, figures)
        self.get_logger().info(message)
        return True, message

    def on_joint_states(self, msg: JointState) -> None:
        try:
            q, _, _ = joint_state_arrays(msg, JOINT_NAMES)
        except ContractError as e:
            self.diag.warn(f'/joint_states ignored: {e}')
            return
        if not np.all(np.isfinite(q)):
            return
        T = self.fk.tool_pose(q)
        pose = PoseStamped(header=Header(stamp=msg.header.stamp, frame_id=FRAME_BASE),
                           pose=_pose(T))
        self.pose_pub.publish(pose)


def _pose(T: np.ndarray) -> Pose:
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in T[:3, 3])
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = \
        float(x), float(y), float(z), float(w)
    return pose


def main(args=None) -> None:
    run_node(IKNode, args)


if __name__ == '__main__':
    main()
