"""planner node: measured grid -> weld plan (seed 001, chapter 2, Algorithm 1, §7.2).

Subscribes ``roboturb/surface/grid`` (latched; taken off DDS in a child process and decoded
here from the bytes, so a grid above the size limit is refused from its header and a large one
never stalls the parameter services); refuses a grid that does not fit the
cell (e.g. in millimetres) at once; plans on a worker thread within a budget derived from the
grid (a newer grid or request cancels the job being planned at its next step; parameters and
services answer meanwhile); publishes
``roboturb/plan`` and ``roboturb/plan/markers`` (latched); ``~/plan`` re-plans, and so does a
change of a weld parameter (config/planner.yaml); the plan can also be written as CSV
(``csv_path``).
A grid that is refused (frame, size, values) or a plan that fails or comes out empty is
reported on /diagnostics; the last good plan stays latched and the node keeps running.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields
from typing import Optional

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA, Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from roboturb_msgs_py import ContractError, cloud_to_grid, plan_to_cloud
from roboturb_msgs_py.budget import Stopped
from roboturb_msgs_py.cell_scale import scale_refusal
from roboturb_msgs_py.files import check_writable_dir
from roboturb_msgs_py.layout import KIND_CONTOUR, KIND_WELD, MAX_GRID_POINTS
from roboturb_msgs_py.names import (
    FRAME_BASE,
    NODE_PLANNER,
    NS_LOOPS_CUT,
    SERVICE_PLAN,
    TOPIC_PLAN,
    TOPIC_PLAN_MARKERS,
    TOPIC_SURFACE_GRID,
)
from roboturb_msgs_py.node_tools import (
    DiagnosticsReporter,
    NodeParameters,
    Worker,
    guarded,
    run_node,
)
from roboturb_msgs_py.params import param
from roboturb_msgs_py.pointcloud import cloud_from_serialized, require_frame
from roboturb_msgs_py.qos import latched_qos
from roboturb_msgs_py.receiver import HEAD_BYTES, Receiver

from .grid_check import PlanError
from .planner import PlanBudget, WeldParameters, load_compiled, plan_weld, write_plan_csv


def _check_csv_path(v: str) -> Optional[str]:
    if not v:
        return None
    from pathlib import Path
    return check_writable_dir(Path(v).parent, 'csv_path folder')


@dataclass
class PlannerSettings(WeldParameters):
    """The planner node's parameters: the weld parameters and where to write the CSV."""

    csv_path: str = param('', 'write the plan as CSV here ("" = no file)', check=_check_csv_path)

    def weld(self) -> WeldParameters:
        return WeldParameters(**{f.name: getattr(self, f.name) for f in fields(WeldParameters)})


def _check_all(s: PlannerSettings) -> Optional[str]:
    try:
        s.weld().validate()
    except PlanError as e:
        return str(e)
    return None


LAYER_COLORS = [(1.0, 0.6, 0.0), (0.9, 0.1, 0.1), (0.1, 0.6, 0.9), (0.2, 0.8, 0.2),
                (0.8, 0.2, 0.8), (0.9, 0.9, 0.1), (0.1, 0.9, 0.8)]
PLAN_SERVICE_TIMEOUT = 600.0   # s
# a grid's message: its points (a cloud from another tool may carry more fields) and header
MAX_GRID_BYTES = 32 * MAX_GRID_POINTS + HEAD_BYTES


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_PLANNER)
        load_compiled()     # the kernels from numba's cache now, not in the first job
        self.diag = DiagnosticsReporter(self)
        self.params = NodeParameters(self, PlannerSettings, _check_all,
                                     on_change=self.on_params_changed)
        self.plan_pub = self.create_publisher(PointCloud2, TOPIC_PLAN, latched_qos())
        self.marker_pub = self.create_publisher(MarkerArray, TOPIC_PLAN_MARKERS, latched_qos())
        self.create_service(Trigger, SERVICE_PLAN, self.on_plan,
                            callback_group=ReentrantCallbackGroup())
        self.worker = Worker(self.on_planned, self.diag)
        self.budget = PlanBudget()
        self.grid: Optional[np.ndarray] = None
        self.published = 0
        self.create_timer(1.0, self.diag.publish)
        self.diag.ok('waiting for a grid', state='waiting')
        # last: a grid may arrive as soon as the receiver is up
        self.receiver = Receiver(self.resolve_topic_name(TOPIC_SURFACE_GRID),
                                 'sensor_msgs/msg/PointCloud2', 'latched_qos',
                                 f'{self.get_name()}_grid_receiver', self.get_namespace(),
                                 self.on_raw_grid, self.on_receiver_exit, MAX_GRID_BYTES)
        if not self.receiver.wait_ready(self):
            self.get_logger().warning('the grid receiver process was not up within 15 s')

    def on_params_changed(self, names: list[str]) -> None:
        # a changed weld parameter replans the current grid (on the worker: the parameter
        # service answers at once)
        if self.grid is not None and set(names) - {'csv_path'}:
            guarded(self.diag, 'replan')(self.start_plan)()

    def on_receiver_exit(self, code: int) -> None:
        """The child process ended on its own: take the grids in this process from now."""
        if not self.context.ok():
            return
        self.diag.error(f'the grid receiver process exited (code {code}); taking grids in the '
                        'planner process from now on')
        self.create_subscription(PointCloud2, TOPIC_SURFACE_GRID, self.on_grid, latched_qos(),
                                 raw=True)

    def destroy_node(self) -> None:
        self.receiver.close()
        super().destroy_node()

    def on_raw_grid(self, raw: np.ndarray, length: int) -> None:
        guarded(self.diag, 'grid')(self._take_grid)(raw, length)

    def on_grid(self, raw: bytes) -> None:
        guarded(self.diag, 'grid')(self._take_grid)(raw, len(raw))

    def _take_grid(self, raw: bytes, length: int) -> None:
        try:
            msg = cloud_from_serialized(raw, MAX_GRID_POINTS, 'grid')
            require_frame(msg, 'grid', FRAME_BASE)
            grid = cloud_to_grid(msg)
            refusal = scale_refusal(grid, 'grid')
            if refusal:
                raise ContractError(refusal)
        except ContractError as e:
            if length > len(raw) and 'above the limit' not in str(e):
                e = ContractError(f'a grid message of {length} bytes is above the '
                                  f'{MAX_GRID_BYTES} bytes a grid may have')
            self.worker.refused(f'{TOPIC_SURFACE_GRID} rejected, the last plan stays latched: {e}',
                                'planning', bool(self.published))
            return
        self.grid = grid
        self.start_plan()

    def start_plan(self) -> int:
        grid, settings = self.grid, self.params.settings()
        return self.worker.start(lambda request: self._plan(request, grid, settings),
                                 f'planning a {grid.shape[0]} x {grid.shape[1]} grid', 'planning')

    def _plan(self, request: int, grid: np.ndarray, settings: PlannerSettings):
        t0 = time.perf_counter()
        progress = self.worker.progress_of(request)
        budget = self.budget.for_grid(grid.shape[0], grid.shape[1],
                                      lambda: not self.worker.is_current(request))
        result = plan_weld(grid, settings.weld(), progress, budget)
        if len(result.plan) == 0 or not result.layers:
            raise PlanError('the plan is empty: ' + ('; '.join(result.warnings) or
                                                     'no eroded region deeper than '
                                                     f'{settings.erosion_threshold} m'))
        return result, settings, time.perf_counter() - t0

    def on_planned(self, request: int, out, error: Optional[BaseException]) -> None:
        with self.worker.lock:
            if self.worker.is_current(request):        # else a newer job runs: say nothing
                self._finish(out, error)

    def _finish(self, out, error: Optional[BaseException]) -> None:
        if error is not None:
            reason = str(error) if isinstance(error, (PlanError, Stopped)) else \
                f'{type(error).__name__}: {error}'
            self.diag.error(f'plan failed, the last plan stays latched: {reason}',
                            state='idle' if self.published else 'waiting')
            return
        result, settings, seconds = out
        stamp = self.get_clock().now().to_msg()
        header = Header(frame_id=FRAME_BASE, stamp=stamp)
        cloud = plan_to_cloud(result.plan, header)
        marks = markers(result.plan, header, result.loops_cut_xyz)
        if settings.csv_path:
            write_plan_csv(settings.csv_path, result.plan)
        self.plan_pub.publish(cloud)
        self.marker_pub.publish(marks)
        self.published += 1
        figures = dict(result.figures)
        for lf in result.layer_figures:
            for k, v in lf.items():
                if k != 'layer':
                    figures[f'layer_{lf["layer"]}_{k}'] = v
        figures['plans_published'] = self.published
        message = (f'{len(result.plan)} points, {len(result.layers)} layers, '
                   f'{figures.get("boundary_loops", 0)} boundary loop(s)')
        self.diag.progress = 100.0
        if result.warnings:
            self.diag.warn(f'{message}; ' + '; '.join(result.warnings), figures, state='idle')
        else:
            self.diag.ok(message, figures, state='idle')
        self.get_logger().info(f'planned: {message} in {seconds:.2f} s')

    def on_plan(self, request, response):
        if self.grid is None:
            response.success, response.message = False, 'no grid received yet'
            return response
        return self.worker.answer(response, self.start_plan(), PLAN_SERVICE_TIMEOUT,
                                  lambda out: f'{len(out[0].plan)} points, '
                                              f'{len(out[0].layers)} layers')


def markers(plan: np.ndarray, header: Header, loops_cut: Optional[np.ndarray] = None
            ) -> MarkerArray:
    """One LINE_STRIP per bead (namespace layer_<k>), the contour in namespace 'contour', and
    the points §2.5 cut out of the paths' loops (M, 3), if any, as POINTS in 'loops_cut'.
    """
    out = MarkerArray()
    out.markers.append(Marker(header=header, action=Marker.DELETEALL))
    if loops_cut is not None and len(loops_cut):
        m = Marker(header=header, ns=NS_LOOPS_CUT, id=0, type=Marker.POINTS, action=Marker.ADD,
                   color=ColorRGBA(r=1.0, g=0.1, b=0.1, a=1.0), lifetime=Duration())
        m.pose.orientation.w = 1.0
        m.scale.x = m.scale.y = 0.002
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in loops_cut]
        out.markers.append(m)
    weld = (plan['kind'] == KIND_WELD) | (plan['kind'] == KIND_CONTOUR)
    keys = np.stack([plan['layer'], plan['bead']], axis=1)[weld]
    pts = np.stack([plan['x'], plan['y'], plan['z']], axis=1)[weld].astype(float)
    if len(keys) == 0:
        return out
    change = np.flatnonzero(np.any(np.diff(keys, axis=0) != 0, axis=1)) + 1
    for seg_keys, seg in zip(np.split(keys, change), np.split(pts, change)):
        layer, bead = int(seg_keys[0, 0]), int(seg_keys[0, 1])
        r, g, b = LAYER_COLORS[layer % len(LAYER_COLORS)]
        m = Marker(header=header, ns='contour' if layer == 0 else f'layer_{layer}', id=bead,
                   type=Marker.LINE_STRIP, action=Marker.ADD,
                   color=ColorRGBA(r=r, g=g, b=b, a=1.0), lifetime=Duration())
        m.pose.orientation.w = 1.0
        m.scale.x = 0.0015
        m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in seg]
        out.markers.append(m)
    return out


def main(args=None) -> None:
    run_node(PlannerNode, args, threads=2)


if __name__ == '__main__':
    main()
