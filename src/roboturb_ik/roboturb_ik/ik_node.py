"""ik node: weld plan -> Roboturb joint trajectories (Davies method with virtual chains).

Subscribes ``roboturb/plan`` (latched) and ``joint_states``; solves the layers named by
``layers`` (the contour and layer 1 by default) on a worker thread, with the obstacles of
``scene_file``; publishes the layer ``publish_layer`` on ``roboturb/joint_trajectory``
(latched: a preview, not a command), writes the Roboturb .dat files and CSVs to
``output_dir``, publishes ``roboturb/tool_pose`` by forward kinematics of ``joint_states``.
``~/solve`` re-solves; ``~/execute`` sends the last solved trajectory to the driver's
``joint_driver/joint_trajectory`` (``auto_execute`` sends each new solution). Nothing partial
is ever published: a plan or a layer that fails is reported on /diagnostics and the last good
trajectory stays latched.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import rclpy
from geometry_msgs.msg import Pose, PoseStamped
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState, PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from roboturb_description.model import encoder_counts, initial_configuration, roboturb_model
from roboturb_description.scene import NO_SCENE, SceneError, describe_scene, scene_parameter
from roboturb_msgs_py import (
    JOINT_NAMES,
    ContractError,
    JointTrajectoryArrays,
    arrays_to_trajectory,
    cloud_to_plan,
)
from roboturb_msgs_py.budget import Stopped
from roboturb_msgs_py.files import check_writable_dir
from roboturb_msgs_py.joint_state import joint_state_arrays
from roboturb_msgs_py.names import (
    FRAME_BASE,
    NODE_IK,
    SERVICE_EXECUTE,
    SERVICE_SOLVE,
    TOPIC_DRIVER_COMMAND,
    TOPIC_JOINT_STATES,
    TOPIC_JOINT_TRAJECTORY,
    TOPIC_PLAN,
    TOPIC_TOOL_POSE,
)
from roboturb_msgs_py.node_tools import (
    DiagnosticsReporter,
    NodeParameters,
    Periodic,
    Worker,
    guarded,
    run_node,
)
from roboturb_msgs_py.params import param
from roboturb_msgs_py.qos import command_qos, joint_states_qos, latched_qos

from .plan_ik import LayerSolution, solve_layers, write_layer_files
from .roboturb import MODE_COLLISION, IKError, RoboturbIK, SolverSettings, load_compiled
from .solver_state import MODE_ROLL, MODE_TWO_PAIRS

SOLVE_SERVICE_TIMEOUT = 600.0   # s
EXECUTE_MATCH_TIMEOUT = 10.0    # s to wait for the driver's subscription


def _check_output_dir(v: str) -> Optional[str]:
    return check_writable_dir(v, 'output_dir')


def _check_scene(v: str) -> Optional[str]:
    try:
        RoboturbIK(scene=scene_parameter(v))
    except (SceneError, ValueError) as e:
        return str(e)
    return None


@dataclass
class IKSettings(SolverSettings):
    """The ik node's parameters: the solver's (SolverSettings' ``param`` fields) and these."""

    layers: list = param([0, 1], 'plan layers to solve (0 = contour)', 0, 1000)
    publish_layer: int = param(1, 'layer published on roboturb/joint_trajectory (one of layers)',
                               0, 1000)
    output_dir: str = param('out/ik', 'folder for the .dat and CSV files ("" = none)',
                            check=_check_output_dir)
    encoder_scaling: bool = param(True, 'also write .dat files scaled to encoder counts')
    scene_file: str = param('', 'scene file with the obstacle planes, monitored points and '
                            'Distmin ("" = the installed default scene, the channel; "none" = '
                            'no obstacles, free mode only)', check=_check_scene)
    initial_configuration: tuple = param(tuple(initial_configuration(roboturb_model())),
                                         'joint values each layer starts from (m, rad)',
                                         -10.0, 10.0, 7)
    press_depth: float = param(0.0, 'the torch tip targets moved this far along the torch axis '
                               'into the surface (a tool pressed on it in position control), m',
                               -0.01, 0.01)
    auto_execute: bool = param(False, 'send each new solution to the driver (default: only '
                               'on ~/execute)')
    tool_pose_rate: float = param(10.0, 'rate of roboturb/tool_pose, from the latest '
                                  'joint_states, Hz', 0.1, 100.0)

    def solver(self) -> RoboturbIK:
        return RoboturbIK(settings=self.solver_settings(), scene=scene_parameter(self.scene_file))


def _check_all(s: IKSettings) -> Optional[str]:
    if s.publish_layer not in s.layers:
        return f'publish_layer {s.publish_layer} is not among layers {list(s.layers)}'
    return None


class IKNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_IK)
        load_compiled()     # the kernels from numba's cache now, not in the first job
        self.diag = DiagnosticsReporter(self)
        self.params = NodeParameters(self, IKSettings, _check_all,
                                     on_change=self.on_params_changed)
        self.traj_pub = self.create_publisher(JointTrajectory, TOPIC_JOINT_TRAJECTORY,
                                              latched_qos())
        self.command_pub = self.create_publisher(JointTrajectory, TOPIC_DRIVER_COMMAND,
                                                 command_qos())
        self.pose_pub = self.create_publisher(PoseStamped, TOPIC_TOOL_POSE, 10)
        self.create_subscription(PointCloud2, TOPIC_PLAN, self.on_plan, latched_qos())
        # joint_states are taken when wanted (tool_pose_rate, arm_moving), not woken for: an
        # executor's wake-up per 100 Hz message cost 10-20 % of a core in Python here
        self.js_taker = rclpy.create_node('_ik_joint_states', context=self.context,
                                          use_global_arguments=False,
                                          start_parameter_services=False)
        js_qos = joint_states_qos()
        js_qos.depth = 1
        # a sampler of the newest state: best effort, so the driver's reliable writer never
        # waits on its acknowledgements (its late match, 1-2 s after the driver's start, still
        # holds that writer ~330 ms once: the main job waits for it before commanding the arm)
        js_qos.reliability = ReliabilityPolicy.BEST_EFFORT
        self.js_lock = threading.Lock()
        self.js_sub = self.js_taker.create_subscription(
            JointState, self.resolve_topic_name(TOPIC_JOINT_STATES), lambda m: None, js_qos)
        services = ReentrantCallbackGroup()
        self.create_service(Trigger, SERVICE_SOLVE, self.on_solve, callback_group=services)
        self.create_service(Trigger, SERVICE_EXECUTE, self.on_execute, callback_group=services)
        self.worker = Worker(self.on_solved, self.diag)
        self.plan: Optional[np.ndarray] = None
        self.solution: Optional[JointTrajectory] = None
        self.solved = 0
        self.last_qd: Optional[np.ndarray] = None
        self.fk = RoboturbIK()
        self.pose_loop = Periodic('tool_pose', lambda: self.params['tool_pose_rate'],
                                  guarded(self.diag, 'tool pose')(self.publish_tool_pose),
                                  self.context.ok)
        self.scene_text = ''
        self.on_params_changed(['scene_file'])
        self.create_timer(1.0, self.diag.publish)
        self.diag.ok(f'waiting for a plan; {self.scene_text}', state='waiting')

    def on_params_changed(self, names: list[str]) -> None:
        """Say which scene is in use (the log and /diagnostics), warn when it is none."""
        if 'scene_file' not in names:
            return
        self.scene_text = describe_scene(scene_parameter(self.params['scene_file']))
        if self.params['scene_file'].strip().lower() == NO_SCENE:
            self.get_logger().warning(f'solving with {self.scene_text}: the walls of the cell '
                                      'are ignored')
        else:
            self.get_logger().info(f'solving in the {self.scene_text}')
        self.diag.keep('scene', self.scene_text)

    # --- solving -----------------------------------------------------------------------------
    def on_plan(self, msg: PointCloud2) -> None:
        guarded(self.diag, 'plan')(self._take_plan)(msg)

    def _take_plan(self, msg: PointCloud2) -> None:
        try:
            plan = cloud_to_plan(msg)
        except ContractError as e:
            self.worker.refused(f'{TOPIC_PLAN} rejected, the last trajectory stays latched: {e}',
                                'solving', bool(self.solved))
            return
        self.plan = plan
        self.start_solve()

    def start_solve(self) -> int:
        plan, settings = self.plan, self.params.settings()
        return self.worker.start(lambda request: self._solve(request, plan, settings),
                                 f'solving layers {list(settings.layers)}', 'solving')

    def _solve(self, request: int, plan: np.ndarray, settings: IKSettings):
        t0 = time.perf_counter()

        report = self.worker.progress_of(request)

        def progress(percent: float) -> None:
            # called after each layer: a newer request or the node's end stops the job here
            if not report(percent):
                raise Stopped(f'solve {request} cancelled', cancelled=True)
        sols = solve_layers(settings.solver(), plan, [int(v) for v in settings.layers],
                            np.array(settings.initial_configuration, dtype=float),
                            progress=progress, press_depth=settings.press_depth)
        chosen = [s for s in sols if s.layer == settings.publish_layer]
        if not chosen:
            raise IKError(f'layer {settings.publish_layer} is not in the plan')
        r = chosen[0].result
        # the message first: a trajectory the contract refuses writes no files either
        traj = arrays_to_trajectory(JointTrajectoryArrays(JOINT_NAMES, r.t, r.q, r.qd, r.qdd),
                                    Header(frame_id=FRAME_BASE))
        if settings.output_dir:
            counts = encoder_counts(self.fk.model) if settings.encoder_scaling else None
            for s in sols:
                write_layer_files(Path(settings.output_dir), s, counts_per_unit=counts)
        return (sols, traj, settings, time.perf_counter() - t0,
                describe_scene(scene_parameter(settings.scene_file)))

    def on_solved(self, request: int, out, error: Optional[BaseException]) -> None:
        with self.worker.lock:
            # else a newer job runs: say nothing
            execute = self.worker.is_current(request) and self._finish(out, error)
        if execute:
            self.execute()

    def _finish(self, out, error: Optional[BaseException]) -> bool:
        """Publish and report a finished job; True when it is to be executed now."""
        known = (IKError, ContractError, OSError, Stopped)
        if error is not None:
            reason = str(error) if isinstance(error, known) else \
                f'{type(error).__name__}: {error}'
            self.diag.error(f'IK failed, nothing published: {reason}',
                            state='idle' if self.solved else 'waiting')
            return False
        sols, traj, settings, seconds, scene_text = out
        self.traj_pub.publish(traj)
        self.solution = traj
        self.solved += 1
        figures = _figures(sols)
        figures.update({'solve_s': seconds, 'solutions': self.solved,
                        'published_layer': settings.publish_layer,
                        'published_points': len(traj.points), 'solved_scene': scene_text})
        message = f'published layer {settings.publish_layer} ({len(traj.points)} points)'
        slowed = [f'layer {s.layer}: {s.stretched} segments slowed, +{s.delay:.2f} s'
                  for s in sols if s.stretched]
        if slowed:
            self.diag.warn(f'{message}; to respect the joint limits ' + '; '.join(slowed),
                           figures, state='solved')
        else:
            self.diag.ok(message, figures, state='solved')
        self.get_logger().info(message)
        if settings.auto_execute:
            if not self.arm_moving():
                return True
            self.diag.warn('new solution while the arm moves: not sent (auto_execute); '
                           'call ~/execute when it is idle', state='solved')
        return False

    def on_solve(self, request, response):
        if self.plan is None:
            response.success, response.message = False, 'no plan received yet'
            return response
        return self.worker.answer(response, self.start_solve(), SOLVE_SERVICE_TIMEOUT,
                                  lambda out: f'solved, {len(out[1].points)} points published')

    # --- execution on command ------------------------------------------------------------------
    def execute(self) -> tuple[bool, str]:
        if self.solution is None:
            return False, 'nothing solved yet'
        # a volatile command reaches only a matched subscriber: wait for the driver's
        deadline = time.monotonic() + EXECUTE_MATCH_TIMEOUT
        while self.command_pub.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                message = (f'no driver subscribed to {TOPIC_DRIVER_COMMAND} within '
                           f'{EXECUTE_MATCH_TIMEOUT:g} s: nothing sent')
                self.diag.error(message)
                return False, message
            time.sleep(0.05)
        msg = self.solution
        msg.header.stamp.sec, msg.header.stamp.nanosec = 0, 0     # start on receipt
        self.command_pub.publish(msg)
        message = f'sent {len(msg.points)} points to {TOPIC_DRIVER_COMMAND}'
        self.diag.ok(message, state='executing sent')
        self.get_logger().info(message)
        return True, message

    def on_execute(self, request, response):
        response.success, response.message = self.execute()
        return response

    def arm_moving(self) -> bool:
        """True when the latest joint_states show a joint moving."""
        self.latest_joint_states()
        return self.last_qd is not None and float(np.abs(self.last_qd).max()) > 1e-4

    def latest_joint_states(self) -> Optional[JointState]:
        """The newest joint_states message since the last call (None: none came)."""
        latest = None
        with self.js_lock:                       # the timer and the worker both ask
            while True:
                taken = self.js_sub.handle.take_message(JointState, False)  # as executors do
                if taken is None:
                    return latest
                latest = taken[0]

    def publish_tool_pose(self) -> None:
        if self.pose_pub.get_subscription_count() == 0:
            return                               # the newest message waits in its queue
        msg = self.latest_joint_states()
        if msg is not None:
            self.on_joint_states(msg)

    def destroy_node(self) -> None:
        self.pose_loop.stop()
        self.js_taker.destroy_node()
        super().destroy_node()

    def on_joint_states(self, msg: JointState) -> None:
        try:
            q, qd, _ = joint_state_arrays(msg, JOINT_NAMES)
        except ContractError as e:
            self.diag.warn(f'{TOPIC_JOINT_STATES} ignored: {e}')
            return
        if not np.all(np.isfinite(q)):
            return
        self.last_qd = qd
        T = self.fk.tool_pose(q)
        pose = PoseStamped(header=Header(stamp=msg.header.stamp, frame_id=FRAME_BASE),
                           pose=_pose(T))
        self.pose_pub.publish(pose)


def _figures(sols: list[LayerSolution]) -> dict:
    figures = {}
    for s in sols:
        r = s.result
        d = r.elbow_distance
        figures.update({f'layer_{s.layer}_points': len(r.t),
                        f'layer_{s.layer}_max_closure': r.max_closure,
                        f'layer_{s.layer}_max_cond': float(r.cond.max()),
                        f'layer_{s.layer}_collision_points': int((r.mode == MODE_COLLISION).sum()),
                        f'layer_{s.layer}_two_pair_points': int((r.mode == MODE_TWO_PAIRS).sum()),
                        f'layer_{s.layer}_roll_held_points': int((r.mode == MODE_ROLL).sum()),
                        f'layer_{s.layer}_switches': len(r.switches),
                        f'layer_{s.layer}_slowed_segments': s.stretched,
                        f'layer_{s.layer}_slowed_by_s': s.delay,
                        f'layer_{s.layer}_min_elbow_distance':
                            float(np.nanmin(d)) if np.isfinite(d).any() else float('nan')})
    return figures


def _pose(T: np.ndarray) -> Pose:
    from scipy.spatial.transform import Rotation
    x, y, z, w = Rotation.from_matrix(T[:3, :3]).as_quat()
    pose = Pose()
    pose.position.x, pose.position.y, pose.position.z = (float(v) for v in T[:3, 3])
    pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = \
        float(x), float(y), float(z), float(w)
    return pose


def main(args=None) -> None:
    run_node(IKNode, args, threads=3)


if __name__ == '__main__':
    main()
