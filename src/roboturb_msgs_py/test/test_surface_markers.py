"""The measured surface as a triangle mesh: checked against the analytic area of the surface,
the count of cells a hole removes, and the winding's normal."""

import numpy as np
import pytest
from std_msgs.msg import Header

from roboturb_msgs_py.surface_markers import grid_triangles, surface_markers


def _plane(rows: int, cols: int, h: float = 0.3, w: float = 0.6) -> np.ndarray:
    """A tilted plane z = 0.2 x + 0.1 y over [0, h] x [0, w] (rows along x, cols along y)."""
    x, y = np.meshgrid(np.linspace(0, h, rows), np.linspace(0, w, cols), indexing='ij')
    return np.stack([x, y, 0.2 * x + 0.1 * y], axis=2)


def _areas(tri: np.ndarray) -> np.ndarray:
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def test_a_plane_is_covered_exactly_once_with_one_winding():
    tri = grid_triangles(_plane(31, 61))
    assert tri.shape == (2 * 30 * 60, 3, 3)
    # the area of z = a x + b y over the rectangle: h w sqrt(1 + a^2 + b^2)
    assert _areas(tri).sum() == pytest.approx(0.3 * 0.6 * np.sqrt(1 + 0.04 + 0.01), rel=1e-12)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # (p00, p10, p11): +x then +x+y is counter-clockwise seen from +z: every normal up
    expected = np.array([-0.2, -0.1, 1.0]) / np.sqrt(1.05)
    assert np.abs(n - expected).max() < 1e-12


def test_a_missing_node_removes_the_triangles_that_touch_it():
    g = _plane(5, 7)
    g[2, 3] = np.nan           # interior node: in 6 of the triangles (the diagonals p00-p11)
    g[0, 0] = np.nan           # corner p00 of one cell: its 2 triangles
    tri = grid_triangles(g)
    assert len(tri) == 2 * 4 * 6 - 6 - 2 and np.isfinite(tri).all()


def test_a_wide_grid_is_drawn_on_a_stride_that_keeps_its_edges():
    g = _plane(1001, 401)
    tri = grid_triangles(g, max_cells=100)
    # stride 10: rows 0, 10, ..., 1000 and cols 0, 10, ..., 400
    assert len(tri) == 2 * 100 * 40
    assert _areas(tri).sum() == pytest.approx(0.3 * 0.6 * np.sqrt(1.05), rel=1e-12)
    assert tri[..., 0].max() == 0.3 and tri[..., 1].max() == 0.6


def test_the_marker_array_clears_then_draws_one_triangle_list():
    header = Header(frame_id='roboturb_base')
    out = surface_markers(_plane(3, 4), header)
    clear, mesh = out.markers
    assert clear.action == clear.DELETEALL
    assert mesh.type == mesh.TRIANGLE_LIST and mesh.header.frame_id == 'roboturb_base'
    assert len(mesh.points) == 3 * 2 * 2 * 3
    assert mesh.color.a > 0 and mesh.pose.orientation.w == 1.0


def test_a_grid_that_is_not_a_grid_is_refused_with_its_shape():
    with pytest.raises(ValueError, match=r'\(1, 5, 3\)'):
        grid_triangles(np.zeros((1, 5, 3)))
