"""Scan files and organizing unorganized clouds into the planner's grid (§2.1), on a blade
written analytically here (independent of the blade generator)."""

import numpy as np
import pytest

from roboturb_sim.organize import OrganizeSettings, holes, organize
from roboturb_sim.scan_files import ScanFileError, read_cloud, write_pcd, write_ply

NOISE = 5e-5
YAW = np.pi / 2
T = np.array([0.30, 0.25, -0.28])
R = np.array([[np.cos(YAW), -np.sin(YAW), 0.0], [np.sin(YAW), np.cos(YAW), 0.0], [0, 0, 1.0]])


def height(x, y, depth=0.0105):
    """A saddle-shaped blade region (R 1.5 m along x, -0.6 m across) with a Gaussian crater."""
    return x ** 2 / 3.0 - y ** 2 / 1.2 - depth * np.exp(-0.5 * ((x / 0.03) ** 2
                                                              + (y / 0.015) ** 2))


def to_base(x, y, z):
    return np.stack([x, y, z], -1) @ R.T + T


def scan(seed=3, n=60000, outliers=0.05, shadow=None, extent=(0.16, 0.085)):
    """Uneven (2x), noisy, shuffled samples with outliers and optionally a shadow (no points
    within radius r of (x, y))."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-extent[0], extent[0], n)
    y = rng.uniform(-extent[1], extent[1], n)
    keep = rng.random(n) < np.where(x > 0, 1.0, 0.5)
    if shadow is not None:
        keep &= np.hypot(x - shadow[0], y - shadow[1]) > shadow[2]
    x, y = x[keep], y[keep]
    P = to_base(x, y, height(x, y) + rng.normal(0, NOISE, len(x)))
    bad = rng.choice(len(P), int(outliers * len(P)), replace=False)
    P[bad] += rng.normal(0, 0.005, (len(bad), 3))
    return P[rng.permutation(len(P))], len(bad)


def blade_frame(G):
    return (G.reshape(-1, 3) - T) @ R


def test_cloud_to_grid_recovers_the_surface_within_the_noise():
    P, n_out = scan()
    o = organize(P, OrganizeSettings(spacing=0.005))
    L = blade_frame(o.grid)
    res = L[:, 2] - height(L[:, 0], L[:, 1])
    assert np.sqrt(np.mean(res ** 2)) <= 1.5 * NOISE
    assert holes(o.grid) == 0 and min(o.grid.shape[:2]) >= 25
    assert 0.8 * n_out <= o.outliers_removed <= 1.5 * n_out    # the count is reported
    assert o.residual_scale == pytest.approx(NOISE, rel=0.3)


def test_a_scanner_shadow_stays_a_hole():
    P, _ = scan(shadow=(0.08, 0.03, 0.012))
    o = organize(P, OrganizeSettings(spacing=0.005))
    L = blade_frame(o.grid).reshape(o.grid.shape)
    r = np.hypot(L[..., 0] - 0.08, L[..., 1] - 0.03)
    missing = ~np.isfinite(o.grid).all(axis=2)
    assert missing[r < 0.012 - 0.008].all()        # inside the shadow: never invented
    assert not missing[r > 0.012 + 0.0075].any()   # elsewhere: all supported


def test_region_of_interest_automatic_around_the_crater():
    P, _ = scan(extent=(0.30, 0.15), n=150000)
    o = organize(P, OrganizeSettings(spacing=0.005, auto_roi=True, auto_margin=0.02))
    L = blade_frame(o.grid)
    assert abs(L[:, 0]).max() < 0.15 and abs(L[:, 1]).max() < 0.1     # cropped
    assert L[:, 2].min() < height(0.0, 0.0) + 1e-3                    # the crater is inside


@pytest.mark.parametrize('fmt', ['ply-ascii', 'ply-le', 'ply-be', 'pcd-ascii', 'pcd-binary',
                                 'xyz', 'csv'])
def test_readers_round_trip(tmp_path, fmt):
    P, _ = scan(n=2000)
    path = tmp_path / {'ply': 'c.ply', 'pcd': 'c.pcd', 'xyz': 'c.xyz', 'csv': 'c.csv'}[
        fmt.split('-')[0]]
    if fmt.startswith('ply'):
        write_ply(path, P, {'ply-ascii': 'ascii', 'ply-le': 'binary_little_endian',
                            'ply-be': 'binary_big_endian'}[fmt])
    elif fmt.startswith('pcd'):
        write_pcd(path, P, binary=fmt == 'pcd-binary')
    elif fmt == 'xyz':
        path.write_text('# x y z\n' + '\n'.join(' '.join(f'{v:.9g}' for v in p) for p in P))
    else:
        path.write_text('x,y,z,intensity\n' + '\n'.join(','.join(f'{v:.9g}' for v in p) + ',7'
                                                        for p in P))
    back = read_cloud(path)
    tol = 1e-7 if fmt == 'pcd-binary' else 1e-9       # PCD as float32
    np.testing.assert_allclose(back, P, atol=tol * 10 if fmt == 'pcd-binary' else tol)


def test_hand_written_big_endian_ply_with_extra_properties(tmp_path):
    """A PLY laid out by hand as another tool writes it: float x y z, an intensity, faces."""
    pts = np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.5]])
    head = (b'ply\nformat binary_big_endian 1.0\ncomment scanner\nelement vertex 2\n'
            b'property float x\nproperty uchar intensity\nproperty float y\nproperty float z\n'
            b'element face 0\nproperty list uchar int vertex_indices\nend_header\n')
    body = b''.join(np.array(p[0], '>f4').tobytes() + bytes([9]) + np.array(p[1:], '>f4')
                    .tobytes() for p in pts)
    (tmp_path / 'h.ply').write_bytes(head + body)
    np.testing.assert_array_equal(read_cloud(tmp_path / 'h.ply'), pts)


@pytest.mark.parametrize('name, content, message', [
    ('a.ply', b'ply\nformat binary_middle_endian 1.0\nend_header\n', 'line 2: unknown PLY'),
    ('b.ply', b'ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n'
     b'end_header\n1 2\n', r"lacks properties \['z'\]"),
    ('c.ply', b'ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n'
     b'property float y\nproperty float z\nend_header\n' + bytes(20),
     'file ends inside the point data'),
    ('d.ply', b'ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n'
     b'property float z\nend_header\n1 2 3\n1 2 zz\n', 'line 9: not numbers'),
    ('e.ply', b'obj\n', 'byte 0: not a ply file'),
    ('f.pcd', b'VERSION 0.7\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA ascii\n1 2 3\n',
     'PCD header lacks FIELDS'),
    ('g.pcd', b'VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nPOINTS 4\n'
     b'DATA binary\n' + bytes(12), 'file ends inside the point data'),
    ('h.pcd', b'VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\n'
     b'DATA binary_compressed\n', 'not supported'),
    ('i.xyz', b'0 0 0\n1 1 1\n2 two 2\n', 'line 3: expected x y z numbers'),
    ('j.xyz', b'0 0 0\nnan 1 1\n', 'point 1 is not finite'),
    ('k.obj', b'v 0 0 0\n', 'unsupported cloud format'),
])
def test_malformed_files_are_refused_with_where(tmp_path, name, content, message):
    (tmp_path / name).write_bytes(content)
    with pytest.raises(ScanFileError, match=message):
        read_cloud(tmp_path / name)


@pytest.mark.parametrize('content', [b'', b'\x93NUMPY\x01\x00v\x00{', b'not an npy file'])
def test_an_empty_or_truncated_npy_grid_is_refused_with_its_name(tmp_path, content):
    from roboturb_sim.blade import check_grid_file
    path = tmp_path / 'grid.npy'
    path.write_bytes(content)
    reason = check_grid_file(str(path))
    assert reason and str(path) in reason and 'not a readable .npy grid' in reason
    if not content:
        assert 'empty file' in reason


def _sparse(path, size=1 << 30, head=b''):
    with open(path, 'wb') as f:
        f.write(head)
        f.truncate(size)
    return path


@pytest.mark.parametrize('name, head, message', [
    ('big.xyz', b'', 'above the 128 MiB a text scan may have'),
    ('big.csv', b'x,y,z\n', 'above the 128 MiB a text scan may have'),
    ('big.txt', b'0 0 0\n', 'above the 128 MiB a text scan may have'),
    ('big.ply', b'', 'byte 0: not a ply file'),
    ('count.ply', b'ply\nformat binary_little_endian 1.0\nelement vertex 80000000\n'
     b'property float x\nproperty float y\nproperty float z\nend_header\n',
     '80000000 points, above the limit'),
    ('noend.ply', b'ply\nformat binary_little_endian 1.0\nelement vertex 3\n',
     "no 'end_header' line in its first 65536 bytes"),
    ('big.pcd', b'', 'byte 0: not a VERSION file'),
    ('ascii.pcd', b'VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n'
     b'POINTS 9000000\nDATA ascii\n', 'above the 128 MiB'),
    ('short.pcd', b'VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n'
     b'POINTS 100000000\nDATA binary\n', 'above the limit'),
])
def test_a_1_gb_file_is_refused_from_its_size_or_header_quickly_and_in_little_memory(
        tmp_path, name, head, message):
    """Size and header first (the readers read 1 GB sparse files whole before: 42-56 s and
    10.4 GB for text, 7 s and 4.9 GB for an 80 M-point PLY)."""
    import time
    import tracemalloc
    path = _sparse(tmp_path / name, head=head)
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(ScanFileError, match=message):
        read_cloud(path)
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert seconds < 2.0 and peak < 1 << 20, (seconds, peak)
    from roboturb_sim.blade import check_grid_file
    assert message.split('(')[0] in (check_grid_file(str(path)) or '') or \
        name == 'ascii.pcd'                 # its size: the body is text


@pytest.mark.parametrize('suffix', ['.ply', '.pcd', '.xyz', '.csv', '.npy'])
def test_an_empty_file_is_refused_by_name(tmp_path, suffix):
    from roboturb_sim.blade import check_grid_file
    path = tmp_path / f'empty{suffix}'
    path.write_bytes(b'')
    reason = check_grid_file(str(path))
    assert reason and str(path) in reason and 'empty file' in reason


def test_a_1_gb_sparse_npy_or_grid_csv_is_refused_from_its_header_or_size(tmp_path):
    import time

    from roboturb_sim.blade import check_grid_file
    npy = tmp_path / 'g.npy'
    with open(npy, 'wb') as f:       # a true header for 10 000 x 10 000 points, no data
        np.lib.format.write_array_header_1_0(f, {'descr': '<f8', 'fortran_order': False,
                                                 'shape': (10000, 10000, 3)})
    header_only = tmp_path / 'h.npy'
    with open(header_only, 'wb') as f:
        np.lib.format.write_array_header_1_0(f, {'descr': '<f8', 'fortran_order': False,
                                                 'shape': (100, 100, 3)})
        f.write(bytes(1000))
    cases = {npy: 'above the limit of', _sparse(tmp_path / 's.npy'): 'not a readable .npy',
             header_only: 'inside the data of 100 x 100 points',
             _sparse(tmp_path / 'g.csv', head=b'row,col,x,y,z\n'): 'above the 128 MiB'}
    for path, message in cases.items():
        t0 = time.perf_counter()
        reason = check_grid_file(str(path))
        assert time.perf_counter() - t0 < 2.0
        assert reason and message in reason and str(path) in reason, reason


def test_a_scan_or_grid_file_in_millimetres_is_refused_with_the_unit(tmp_path):
    from roboturb_sim.blade import blade_grid, check_grid_file
    from roboturb_sim.organize import load_scan
    grid = blade_grid() * 1000.0
    np.save(tmp_path / 'mm.npy', grid)
    reason = check_grid_file(str(tmp_path / 'mm.npy'))
    assert reason and 'is it in millimetres? grids are in metres' in reason
    write_ply(tmp_path / 'mm.ply', grid.reshape(-1, 3))
    with pytest.raises(ValueError, match='is it in millimetres\\? scans are in metres'):
        load_scan(tmp_path / 'mm.ply')
