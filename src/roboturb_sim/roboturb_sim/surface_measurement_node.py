"""surface_measurement node: stands in for the 3D laser scanner.

Publishes the measured blade as an organized PointCloud2 on /roboturb/surface/grid (latched):
the embedded default blade with its cavitation crater (blade.py), or a grid replayed from a file
(``grid_file``: .npy (rows, cols, 3) or CSV row,col,x,y,z). Republishes when a parameter changes;
``~/measure`` scans again (the noise of scan k uses seed + k, so runs are reproducible).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from roboturb_msgs_py import grid_to_cloud
from roboturb_msgs_py.names import (FRAME_BASE, NODE_SURFACE_MEASUREMENT, SERVICE_MEASURE,
                                    TOPIC_SURFACE_GRID)
from roboturb_msgs_py.node_tools import (DiagnosticsReporter, ParamSpec, declare_parameters,
                                         run_node)
from roboturb_msgs_py.qos import latched_qos

from .blade import BladeSpec, blade_grid, load_grid

_DOC = {
    'length': ('region length along the blade frame x (long direction), m', 0.01, 5.0),
    'width': ('region width along y, m', 0.01, 5.0),
    'spacing': ('grid spacing of the scan, m', 1e-4, 0.1),
    'r_long': ('radius of curvature along x (> 0 bends towards +z), m', -100.0, 100.0),
    'r_across': ('radius of curvature along y, m', -100.0, 100.0),
    'crater_depth': ('maximum depth of the crater, m', 0.0, 0.2),
    'pits': ('number of small pits in the crater', 0, 10000),
    'pit_depth': ('largest pit depth, m', 0.0, 0.01),
    'pit_sigma': ('pit radius (one sigma), m', 1e-4, 0.05),
    'noise': ('laser noise, one sigma along z, m', 0.0, 0.01),
    'dropout': ('fraction of interior points lost (NaN)', 0.0, 0.49),
    'seed': ('random seed of the scan', 0, 2 ** 31 - 1),
    'position': ('blade frame origin in roboturb_base, m', -10.0, 10.0),
    'rpy': ('blade frame roll, pitch, yaw in roboturb_base, rad', -7.0, 7.0),
}


def _specs() -> list[ParamSpec]:
    d = BladeSpec()
    out = []
    for f in fields(BladeSpec):
        if f.name == 'crater_lobes':
            continue
        desc, lo, hi = _DOC[f.name]
        v = getattr(d, f.name)
        if isinstance(v, tuple):
            v = [float(x) for x in v]
        out.append(ParamSpec(f.name, v, desc, lo, hi, 3 if isinstance(v, list) else None))
    out.append(ParamSpec('grid_file', '', 'replay this grid file instead of the default blade'))
    out.append(ParamSpec('frame_id', FRAME_BASE, 'frame of the published grid'))
    return out


class SurfaceMeasurementNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_SURFACE_MEASUREMENT)
        self.params = declare_parameters(self, _specs())
        self.diag = DiagnosticsReporter(self)
        self.pub = self.create_publisher(PointCloud2, TOPIC_SURFACE_GRID, latched_qos())
        self.create_service(Trigger, SERVICE_MEASURE, self.on_measure)
        self.add_post_set_parameters_callback(self.on_params_set)
        self.scan = 0
        self.create_timer(1.0, self.diag.publish)
        self.measure()

    def spec(self) -> BladeSpec:
        values = {f.name: self.params[f.name] for f in fields(BladeSpec)
                  if f.name != 'crater_lobes'}
        values['position'] = tuple(values['position'])
        values['rpy'] = tuple(values['rpy'])
        values['seed'] = int(values['seed']) + self.scan
        return BladeSpec(**values)

    def measure(self) -> tuple[bool, str]:
        try:
            if self.params['grid_file']:
                grid = load_grid(self.params['grid_file'])
                source = self.params['grid_file']
            else:
                grid = blade_grid(self.spec())
                source = 'default blade'
        except (ValueError, OSError) as e:
            self.diag.error(f'no scan: {e}')
            return False, str(e)
        header = Header(frame_id=self.params['frame_id'], stamp=self.get_clock().now().to_msg())
        self.pub.publish(grid_to_cloud(grid, header))
        missing = int((~np.isfinite(grid).all(axis=2)).sum())
        message = f'published {grid.shape[0]} x {grid.shape[1]} grid ({source}, scan {self.scan})'
        self.diag.ok(message, {'rows': grid.shape[0], 'cols': grid.shape[1],
                               'missing_points': missing})
        self.get_logger().info(message)
        return True, message

    def on_measure(self, request, response):
        self.scan += 1
        response.success, response.message = self.measure()
        return response

    def on_params_set(self, params) -> None:
        for p in params:
            self.params[p.name] = p.value
        self.measure()


def main(args=None) -> None:
    run_node(SurfaceMeasurementNode, args)


if __name__ == '__main__':
    main()
