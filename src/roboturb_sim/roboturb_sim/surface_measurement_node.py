"""surface_measurement node: stands in for the 3D laser scanner.

Publishes the measured blade as an organized PointCloud2 on ``roboturb/surface/grid`` (latched):
the embedded default blade with its cavitation crater (blade.py), or a grid replayed from a file
(``grid_file``: .npy (rows, cols, 3) or CSV row,col,x,y,z, checked on set), or an
unorganized scan organized into the grid (a PLY, PCD or XYZ/CSV file in ``grid_file``, or
clouds on ``raw_cloud_topic``; organize.py). Republishes when a
parameter changes; ``~/measure`` scans again (the noise of scan k uses seed + k, so runs are
reproducible). Shows the scene (the walls of ``scene_file``) on ``roboturb/scene/markers``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from roboturb_description.scene import SceneError, describe_scene, scene_parameter
from roboturb_msgs_py import ContractError, grid_to_cloud, read_points
from roboturb_msgs_py.names import (
    FRAME_BASE,
    NODE_SURFACE_MEASUREMENT,
    SERVICE_MEASURE,
    TOPIC_SCENE_MARKERS,
    TOPIC_SURFACE_GRID,
    TOPIC_SURFACE_MARKERS,
)
from roboturb_msgs_py.node_tools import DiagnosticsReporter, NodeParameters, guarded, run_node
from roboturb_msgs_py.params import param
from roboturb_msgs_py.pointcloud import require_frame
from roboturb_msgs_py.qos import latched_qos
from roboturb_msgs_py.scene_markers import scene_markers
from roboturb_msgs_py.surface_markers import surface_markers

from .blade import BladeSpec, blade_grid, check_grid_file
from .organize import OrganizeError, OrganizeSettings, holes, load_scan, organize


def _check_scene(path: str) -> Optional[str]:
    try:
        scene_parameter(path)
    except SceneError as e:
        return str(e)
    return None


@dataclass
class SurfaceMeasurementSettings(BladeSpec):
    """The scanner's parameters: the default blade's, a grid file to replay, the frame, the
    scene shown in RViz.
    """

    grid_file: str = param('', 'replay this grid file (.npy or .csv) instead of the default '
                           'blade ("" = the default blade)', check=check_grid_file)
    frame_id: str = param(FRAME_BASE, 'frame of the published grid (the contract requires '
                          f'{FRAME_BASE})')
    scene_file: str = param('', 'scene shown on roboturb/scene/markers, the same the IK avoids '
                            'and the driver guards ("" = the installed default scene, "none" = '
                            'no obstacles)', check=_check_scene)
    raw_cloud_topic: str = param('', 'organize unorganized clouds (PointCloud2, height 1, in '
                                 'roboturb_base) from this topic into the grid ("" = none)')
    roi_min: tuple = param((0.0, 0.0, 0.0), 'region of interest of a cloud, lower corner in '
                           'roboturb_base, m (roi_min = roi_max: none)', -10.0, 10.0, 3)
    roi_max: tuple = param((0.0, 0.0, 0.0), 'region of interest of a cloud, upper corner, m',
                           -10.0, 10.0, 3)
    auto_roi: bool = param(False, 'region of interest of a cloud: around its deepest '
                           'deviation from a smooth fit')
    outlier_sigma: float = param(4.0, 'cloud points farther than this many robust sigmas from '
                                 'the local fit are outliers', 1.0, 100.0)

    def organize_settings(self) -> OrganizeSettings:
        box = tuple(self.roi_min) != tuple(self.roi_max)
        return OrganizeSettings(spacing=self.spacing, roi_min=self.roi_min if box else None,
                                roi_max=self.roi_max if box else None, auto_roi=self.auto_roi,
                                outlier_sigma=self.outlier_sigma)

    def blade(self, scan: int) -> BladeSpec:
        """The blade of scan number ``scan`` (its noise seeded with seed + scan)."""
        values = {k: getattr(self, k) for k in BladeSpec.__dataclass_fields__}
        values['seed'] = int(self.seed) + scan
        return BladeSpec(**values)


def _check_all(s: SurfaceMeasurementSettings) -> Optional[str]:
    if s.grid_file:
        return None
    try:
        s.blade(0).validate()
    except ValueError as e:
        return str(e)
    return None


class SurfaceMeasurementNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_SURFACE_MEASUREMENT)
        self.diag = DiagnosticsReporter(self)
        self.params = NodeParameters(self, SurfaceMeasurementSettings, _check_all,
                                     on_change=self.on_params_changed)
        self.pub = self.create_publisher(PointCloud2, TOPIC_SURFACE_GRID, latched_qos())
        self.scene_pub = self.create_publisher(MarkerArray, TOPIC_SCENE_MARKERS, latched_qos())
        self.mesh_pub = self.create_publisher(MarkerArray, TOPIC_SURFACE_MARKERS,
                                              latched_qos())
        self.create_service(Trigger, SERVICE_MEASURE, self.on_measure)
        self.scan = 0
        self.cloud_grid: Optional[tuple[np.ndarray, str]] = None
        self.cloud_sub = None
        self.subscribe_clouds()
        self.create_timer(1.0, self.diag.publish)
        self.publish_scene()
        self.measure()

    def measure(self) -> tuple[bool, str]:
        s = self.params.settings()
        try:
            if s.grid_file:
                grid, source = load_scan(s.grid_file, s.organize_settings())
            elif self.cloud_grid is not None:
                grid, source = self.cloud_grid
            else:
                grid, source = blade_grid(s.blade(self.scan)), 'default blade'
        except (ValueError, OSError) as e:
            self.diag.error(f'no scan, the last grid stays latched: {e}', state='idle')
            return False, str(e)
        if len(source) > 200:
            self.get_logger().info(source)
        header = Header(frame_id=s.frame_id, stamp=self.get_clock().now().to_msg())
        cloud, mesh = grid_to_cloud(grid, header), surface_markers(grid, header)
        self.pub.publish(cloud)
        self.mesh_pub.publish(mesh)
        missing = int((~np.isfinite(grid).all(axis=2)).sum())
        message = f'published {grid.shape[0]} x {grid.shape[1]} grid ({source}, scan {self.scan})'
        self.diag.ok(message, {'rows': grid.shape[0], 'cols': grid.shape[1],
                               'missing_points': missing, 'scan': self.scan}, state='idle')
        self.get_logger().info(message)
        return True, message

    def subscribe_clouds(self) -> None:
        if self.cloud_sub is not None:
            self.destroy_subscription(self.cloud_sub)
            self.cloud_sub = None
        topic = self.params['raw_cloud_topic']
        if topic:
            self.cloud_sub = self.create_subscription(PointCloud2, topic, self.on_cloud, 1)

    def on_cloud(self, msg: PointCloud2) -> None:
        guarded(self.diag, 'raw cloud')(self._take_cloud)(msg)

    def _take_cloud(self, msg: PointCloud2) -> None:
        try:
            require_frame(msg, 'cloud', FRAME_BASE)
            pts = read_points(msg).reshape(-1)
            P = np.stack([pts['x'], pts['y'], pts['z']], axis=1).astype(float)
            P = P[np.isfinite(P).all(axis=1)]
            o = organize(P, self.params.settings().organize_settings())
        except (ContractError, OrganizeError) as e:
            self.diag.error(f'raw cloud rejected, the last grid stays latched: {e}')
            return
        self.cloud_grid = (o.grid, f'raw cloud: {len(P)} points, {o.outliers_removed} '
                                   f'outliers removed, {holes(o.grid)} nodes without support')
        self.measure()

    def publish_scene(self) -> None:
        try:
            scene = scene_parameter(self.params['scene_file'])
        except SceneError as e:
            self.diag.error(f'scene not shown: {e}')
            return
        header = Header(frame_id=FRAME_BASE, stamp=self.get_clock().now().to_msg())
        self.scene_pub.publish(scene_markers(scene, header))
        self.diag.keep('scene', describe_scene(scene))
        self.get_logger().info(f'showing {describe_scene(scene)}')

    def on_measure(self, request, response):
        self.scan += 1
        response.success, response.message = self.measure()
        return response

    def on_params_changed(self, names: list[str]) -> None:
        # runs inside the parameter service: report, never raise
        guarded(self.diag, 'rescan')(self._apply)(names)

    def _apply(self, names: list[str]) -> None:
        if 'scene_file' in names:
            self.publish_scene()
        if 'raw_cloud_topic' in names:
            self.subscribe_clouds()
        if set(names) - {'scene_file', 'raw_cloud_topic'}:
            self.measure()


def main(args=None) -> None:
    run_node(SurfaceMeasurementNode, args)


if __name__ == '__main__':
    main()
