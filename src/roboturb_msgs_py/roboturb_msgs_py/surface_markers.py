"""The measured surface as a visualization_msgs/MarkerArray (``roboturb/surface/markers``).

An ordered grid (rows, cols, 3) in metres is drawn as one TRIANGLE_LIST: every cell split
along its diagonal into two triangles, a triangle kept when its three nodes are measured
(finite), so a hole in the scan is a hole in the mesh. Grids wider than MAX_CELLS cells a side
are drawn on every k-th row and column (the display needs no more; the plan uses the grid).
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

MAX_CELLS = 150         # cells per side drawn at most (2 x 150^2 triangles, 135 000 points)
COLOR = ColorRGBA(r=0.75, g=0.55, b=0.3, a=0.9)     # a bronze blade


def grid_triangles(grid: np.ndarray, max_cells: int = MAX_CELLS) -> np.ndarray:
    """Triangles (T, 3, 3) [m] of the grid (rows, cols, 3), with consistent winding
    (p00, p10, p11) and (p00, p11, p01); the stride keeps at most ``max_cells`` cells a side.
    """
    g = np.asarray(grid, float)
    if g.ndim != 3 or g.shape[2] != 3 or min(g.shape[:2]) < 2:
        raise ValueError(f'grid: expected (rows >= 2, cols >= 2, 3), got {g.shape}')
    step = max(1, math.ceil((max(g.shape[:2]) - 1) / max_cells))
    rows = np.unique(np.r_[np.arange(0, g.shape[0], step), g.shape[0] - 1])
    cols = np.unique(np.r_[np.arange(0, g.shape[1], step), g.shape[1] - 1])
    g = g[np.ix_(rows, cols)]
    p00, p01, p10, p11 = g[:-1, :-1], g[:-1, 1:], g[1:, :-1], g[1:, 1:]
    tri = np.concatenate([np.stack([p00, p10, p11], axis=2).reshape(-1, 3, 3),
                          np.stack([p00, p11, p01], axis=2).reshape(-1, 3, 3)])
    return tri[np.isfinite(tri).all(axis=(1, 2))]


def surface_markers(grid: np.ndarray, header: Header) -> MarkerArray:
    """DELETEALL, then the grid's TRIANGLE_LIST (namespace ``surface``, id 0) in
    ``header.frame_id``.
    """
    out = MarkerArray()
    out.markers.append(Marker(header=header, action=Marker.DELETEALL))
    tri = grid_triangles(grid).reshape(-1, 3)
    m = Marker(header=header, ns='surface', id=0, type=Marker.TRIANGLE_LIST,
               action=Marker.ADD, color=COLOR)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = 1.0
    m.points = [Point(x=x, y=y, z=z) for x, y, z in tri.tolist()]
    out.markers.append(m)
    return out
