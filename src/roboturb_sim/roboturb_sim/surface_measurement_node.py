"""surface_measurement node: stands in for the 3D laser scanner.

Publishes the measured blade as an organized PointCloud2 on ``roboturb/surface/grid`` (latched):
the embedded default blade with its cavitation crater (blade.py), or a grid replayed from a file
(``grid_file``: .npy (rows, cols, 3) or CSV row,col,x,y,z, checked on set). Republishes when a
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

from roboturb_description.scene import SceneError, load_scene
from roboturb_msgs_py import grid_to_cloud
from roboturb_msgs_py.names import (
    FRAME_BASE,
    NODE_SURFACE_MEASUREMENT,
    SERVICE_MEASURE,
    TOPIC_SCENE_MARKERS,
    TOPIC_SURFACE_GRID,
)
from roboturb_msgs_py.node_tools import DiagnosticsReporter, NodeParameters, guarded, run_node
from roboturb_msgs_py.params import param
from roboturb_msgs_py.qos import latched_qos
from roboturb_msgs_py.scene_markers import scene_markers

from .blade import BladeSpec, blade_grid, check_grid_file, load_grid


def _check_scene(path: str) -> Optional[str]:
    try:
        load_scene(path or None)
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
    scene_file: str = param('', 'scene shown on roboturb/scene/markers ("" = the installed '
                            'default scene)', check=_check_scene)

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
        self.create_service(Trigger, SERVICE_MEASURE, self.on_measure)
        self.scan = 0
        self.create_timer(1.0, self.diag.publish)
        self.publish_scene()
        self.measure()

    def measure(self) -> tuple[bool, str]:
        s = self.params.settings()
        try:
            if s.grid_file:
                grid, source = load_grid(s.grid_file), s.grid_file
            else:
                grid, source = blade_grid(s.blade(self.scan)), 'default blade'
        except (ValueError, OSError) as e:
            self.diag.error(f'no scan, the last grid stays latched: {e}', state='idle')
            return False, str(e)
        header = Header(frame_id=s.frame_id, stamp=self.get_clock().now().to_msg())
        self.pub.publish(grid_to_cloud(grid, header))
        missing = int((~np.isfinite(grid).all(axis=2)).sum())
        message = f'published {grid.shape[0]} x {grid.shape[1]} grid ({source}, scan {self.scan})'
        self.diag.ok(message, {'rows': grid.shape[0], 'cols': grid.shape[1],
                               'missing_points': missing, 'scan': self.scan}, state='idle')
        self.get_logger().info(message)
        return True, message

    def publish_scene(self) -> None:
        try:
            scene = load_scene(self.params['scene_file'] or None)
        except SceneError as e:
            self.diag.error(f'scene not shown: {e}')
            return
        header = Header(frame_id=FRAME_BASE, stamp=self.get_clock().now().to_msg())
        self.scene_pub.publish(scene_markers(scene, header))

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
        if set(names) - {'scene_file'}:
            self.measure()


def main(args=None) -> None:
    run_node(SurfaceMeasurementNode, args)


if __name__ == '__main__':
    main()
