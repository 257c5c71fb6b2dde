"""Real scans in: an unorganized cloud organized into the grid plans as the original grid does,
and a raw cloud on a topic becomes the published grid (over DDS)."""

import sys
from pathlib import Path

import numpy as np
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from roboturb_msgs_py import cloud_to_grid, create_cloud
from roboturb_msgs_py.qos import latched_qos
from roboturb_planner.planner import plan_weld
from roboturb_sim.organize import OrganizeSettings, organize

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'roboturb_sim' / 'test'))
from test_scans import R, T, height, scan, to_base  # noqa: E402  (the analytic blade, once)


def _original_grid():
    x = np.arange(-0.15, 0.15 + 1e-9, 0.005)
    y = np.arange(-0.075, 0.075 + 1e-9, 0.005)
    X, Y = np.meshgrid(x, y)
    return to_base(X, Y, height(X, Y))


def test_organized_scan_plans_like_the_original_grid():
    G = _original_grid()
    P, _ = scan()
    box = G.reshape(-1, 3)
    o = organize(P, OrganizeSettings(spacing=0.005, roi_min=box.min(0) - [0.0026, 0.0026, 1],
                                     roi_max=box.max(0) + [0.0026, 0.0026, 1]))
    a, b = plan_weld(G), plan_weld(o.grid)
    assert len(b.layers) == len(a.layers) == 4              # ceil(10.5 / 3)
    la, lb = a.figures['boundary_length_m'], b.figures['boundary_length_m']
    assert abs(lb - la) <= 0.02 * la


def test_raw_cloud_topic_becomes_the_grid(graph, probe):
    P, _ = scan(n=30000)
    sm = graph.ros_run('roboturb_sim', 'surface_measurement_node',
                       ['--ros-args', '-p', 'raw_cloud_topic:=scanner/points'])
    grids = []
    probe.node.create_subscription(PointCloud2, '/roboturb/surface/grid', grids.append,
                                   latched_qos())
    probe.spin_until(lambda: grids, 60, 'the default grid', [sm])
    pub = probe.node.create_publisher(PointCloud2, '/scanner/points', 1)
    probe.spin_until(lambda: pub.get_subscription_count() > 0, 30, 'the cloud subscription')
    pts = np.zeros(len(P), dtype=[('x', '<f4'), ('y', '<f4'), ('z', '<f4')])
    pts['x'], pts['y'], pts['z'] = P.T
    grids.clear()
    pub.publish(create_cloud(Header(frame_id='roboturb_base'), pts, is_dense=True))
    probe.spin_until(lambda: grids, 60, 'the organized grid', [sm])
    g = cloud_to_grid(grids[-1])
    L = (g.reshape(-1, 3) - T) @ R
    ok = np.isfinite(L).all(axis=1)
    assert ok.mean() > 0.9 and g.shape[0] > 20 and g.shape[1] > 40
    res = L[ok, 2] - height(L[ok, 0], L[ok, 1])
    assert np.sqrt(np.mean(res ** 2)) < 1e-4


def test_scan_file_in_any_format_to_grid_and_figures(tmp_path):
    """A scan saved as PLY and PCD: the same grid from both, and the density/residual maps."""
    from roboturb_msgs_py.figure_files import read_axes_labels, unlabelled
    from roboturb_sim.organize import load_scan, write_figures
    from roboturb_sim.scan_files import read_cloud, write_pcd, write_ply
    P, _ = scan(n=30000)
    write_ply(tmp_path / 'scan.ply', P)
    write_pcd(tmp_path / 'scan.pcd', P, binary=False)
    settings = OrganizeSettings(spacing=0.005)
    g_ply, what = load_scan(tmp_path / 'scan.ply', settings)
    g_pcd, _ = load_scan(tmp_path / 'scan.pcd', settings)
    assert 'outliers removed' in what
    np.testing.assert_allclose(g_pcd, g_ply, atol=1e-6)        # PCD stores float32
    o = organize(read_cloud(tmp_path / 'scan.ply'), settings)
    from PIL import Image
    for png in write_figures(o, tmp_path / 'figs'):
        im = Image.open(png)
        assert im.size[0] > 300 and len(np.unique(np.asarray(im.convert('L')))) > 20
        assert not unlabelled(read_axes_labels(png))
