"""planner node: measured grid -> weld plan (seed 001, chapter 2, Algorithm 1, §7.2).

Subscribes /roboturb/surface/grid (latched); plans; publishes /roboturb/plan (latched) and
/roboturb/plan/markers (latched); ``~/plan`` re-plans; weld parameters are ROS parameters
(config/planner.yaml); the plan can also be written as CSV (``csv_path``). Bad grids and bad
parameters are reported on /diagnostics; the node keeps running.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Optional

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA, Header
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from roboturb_msgs_py import ContractError, cloud_to_grid, plan_to_cloud
from roboturb_msgs_py.names import (FRAME_BASE, NODE_PLANNER, SERVICE_PLAN, TOPIC_PLAN,
                                    TOPIC_PLAN_MARKERS, TOPIC_SURFACE_GRID)
from roboturb_msgs_py.node_tools import (DiagnosticsReporter, ParamSpec, declare_parameters,
                                         run_node)
from roboturb_msgs_py.qos import latched_qos

from .grid_check import PlanError
from .planner import WeldParameters, plan_weld, write_plan_csv
from .weld_plan import KIND_CONTOUR, KIND_WELD

_DESCRIPTIONS = {
    'dc': ('distance between beads of a layer, m', 1e-4, 0.1),
    'cd': ('layer height (bead height), m', 1e-4, 0.05),
    'w': ('electrode tip to surface distance of eq. 2.5, m', 0.0, 0.1),
    'delta': ('chord tolerance of eq. 2.1, m', 1e-7, 0.01),
    'eps': ('intersection tolerance: largest final box diagonal, m', 1e-7, 0.01),
    'weld_speed': ('weld speed, m/s', 1e-4, 1.0),
    'return_speed': ('return speed (pilot arc only), m/s', 1e-4, 1.0),
    'transit_speed': ('transit speed between beads, m/s', 1e-4, 1.0),
    'contour_speed': ('speed along the contour (layer 0), m/s', 1e-4, 1.0),
    'max_layers': ('largest number of layers', 1, 1000),
    'path_direction': ("'auto' (the region's long direction), 'u' or 'v'", None, None),
    'erosion_threshold': ('depth below the reference that counts as erosion, m', 0.0, 0.05),
    'lead_in': ('time before the first sample of each layer, s', 0.0, 60.0),
    'dwell': ('time at each change of segment, s', 0.0, 60.0),
    'max_step': ('longest step along a straight path, m', 1e-4, 0.1),
    'dense_step': ('spacing of the dense path polylines, m', 1e-5, 0.01),
    'outward': ('the side of the surface the torch and scanner are on (3-vector)', -1.0, 1.0),
    'max_hole_fraction': ('largest fraction of missing points that is filled', 0.0, 0.5),
    'max_hole_points': ('largest hole (points) that is filled', 0, 10000),
}


def _check_direction(v) -> Optional[str]:
    return None if v in ('auto', 'u', 'v') else f"path_direction must be 'auto', 'u' or 'v', got {v!r}"


def _nonzero(v) -> Optional[str]:
    return None if np.linalg.norm(v) > 1e-9 else 'outward must be a non-zero vector'


def _specs() -> list[ParamSpec]:
    defaults = WeldParameters()
    out = []
    for f in fields(WeldParameters):
        desc, lo, hi = _DESCRIPTIONS[f.name]
        value = getattr(defaults, f.name)
        if isinstance(value, tuple):
            value = [float(x) for x in value]
        check = _check_direction if f.name == 'path_direction' else (
            _nonzero if f.name == 'outward' else None)
        out.append(ParamSpec(f.name, value, desc, lo, hi, 3 if f.name == 'outward' else None,
                             check))
    out.append(ParamSpec('csv_path', '', 'write the plan as CSV here ("" = no file)'))
    return out


LAYER_COLORS = [(1.0, 0.6, 0.0), (0.9, 0.1, 0.1), (0.1, 0.6, 0.9), (0.2, 0.8, 0.2),
                (0.8, 0.2, 0.8), (0.9, 0.9, 0.1), (0.1, 0.9, 0.8)]


class PlannerNode(Node):
    def __init__(self) -> None:
        super().__init__(NODE_PLANNER)
        self.params = declare_parameters(self, _specs())
        self.diag = DiagnosticsReporter(self)
        self.plan_pub = self.create_publisher(PointCloud2, TOPIC_PLAN, latched_qos())
        self.marker_pub = self.create_publisher(MarkerArray, TOPIC_PLAN_MARKERS, latched_qos())
        self.create_subscription(PointCloud2, TOPIC_SURFACE_GRID, self.on_grid, latched_qos())
        self.create_service(Trigger, SERVICE_PLAN, self.on_plan)
        self.add_post_set_parameters_callback(self.on_params_set)
        self.grid: Optional[np.ndarray] = None
        self.create_timer(1.0, self.diag.publish)
        self.diag.ok('waiting for a grid')

    def on_params_set(self, params) -> None:
        for p in params:
            self.params[p.name] = p.value

    def weld_parameters(self) -> WeldParameters:
        values = {f.name: self.params[f.name] for f in fields(WeldParameters)}
        values['outward'] = tuple(values['outward'])
        return WeldParameters.from_dict(values)

    def on_grid(self, msg: PointCloud2) -> None:
        try:
            self.grid = cloud_to_grid(msg)
        except ContractError as e:
            self.diag.error(f'/roboturb/surface/grid rejected: {e}')
            return
        self.plan()

    def on_plan(self, request, response):
        if self.grid is None:
            response.success, response.message = False, 'no grid received yet'
            return response
        response.success, response.message = self.plan()
        return response

    def plan(self) -> tuple[bool, str]:
        try:
            result = plan_weld(self.grid, self.weld_parameters())
        except PlanError as e:
            self.diag.error(f'plan failed: {e}')
            return False, str(e)
        stamp = self.get_clock().now().to_msg()
        header = Header(frame_id=FRAME_BASE, stamp=stamp)
        self.plan_pub.publish(plan_to_cloud(result.plan, header))
        self.marker_pub.publish(markers(result.plan, header))
        if self.params['csv_path']:
            write_plan_csv(self.params['csv_path'], result.plan)
        figures = dict(result.figures)
        for lf in result.layer_figures:
            for k, v in lf.items():
                if k != 'layer':
                    figures[f'layer_{lf["layer"]}_{k}'] = v
        message = (f'{len(result.plan)} points, {len(result.layers)} layers, '
                   f'{figures.get("boundary_loops", 0)} boundary loop(s)')
        if result.warnings:
            self.diag.warn(f'{message}; ' + '; '.join(result.warnings), figures)
        else:
            self.diag.ok(message, figures)
        self.get_logger().info(f'planned: {message} in {result.figures["total_s"]:.2f} s')
        return True, message


def markers(plan: np.ndarray, header: Header) -> MarkerArray:
    """One LINE_STRIP per bead (namespace layer_<k>), the contour in namespace 'contour'."""
    out = MarkerArray()
    out.markers.append(Marker(header=header, action=Marker.DELETEALL))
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
    run_node(PlannerNode, args)


if __name__ == '__main__':
    main()
