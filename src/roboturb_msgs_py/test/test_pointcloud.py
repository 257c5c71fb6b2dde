"""Round trips and foreign layouts of the PointCloud2 converters (issue 2 acceptance)."""

import array

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from roboturb_msgs_py import ContractError, cloud_to_grid, cloud_to_plan, grid_to_cloud
from roboturb_msgs_py.finite_kernel import copy_missing_nan, count_missing, set_missing_nan
from roboturb_msgs_py.layout import PLAN_DTYPE, empty_plan
from roboturb_msgs_py.plan import plan_to_cloud
from roboturb_msgs_py.pointcloud import cloud_from_serialized, read_points

HEADER = Header(frame_id='roboturb_base')
finite_f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(hnp.arrays(np.float32, hnp.array_shapes(min_dims=2, max_dims=2, min_side=2, max_side=30),
                  elements=finite_f32),
       st.data())
def test_grid_round_trip_is_bit_exact_with_nan_holes(zgrid, data):
    rows, cols = zgrid.shape
    grid = np.stack([zgrid, zgrid[::-1], -zgrid], axis=-1).astype(np.float32)
    holes = data.draw(hnp.arrays(bool, (rows, cols)))
    grid[holes] = np.nan
    cloud = grid_to_cloud(grid, HEADER)
    assert (cloud.height, cloud.width) == (rows, cols)
    assert cloud.is_dense == (not holes.any())
    back = cloud_to_grid(cloud, dtype=np.float32)
    assert back.tobytes() == grid.tobytes()
    assert np.array_equal(np.isnan(back).any(axis=2), holes)
    assert np.array_equal(back[~holes], grid[~holes])


def test_partial_nan_point_becomes_all_nan():
    grid = np.zeros((3, 4, 3))
    grid[1, 2, 0] = np.nan
    back = cloud_to_grid(grid_to_cloud(grid, HEADER))
    assert np.isnan(back[1, 2]).all() and np.isfinite(np.delete(back.reshape(-1, 3), 6, 0)).all()
    assert np.isnan(grid[1, 2]).sum() == 1                     # the caller's grid untouched


def test_decode_is_a_view_of_the_message_unless_asked_or_needed():
    grid = np.arange(36, dtype=np.float32).reshape(3, 4, 3)
    grid[2, 1] = np.nan
    cloud = grid_to_cloud(grid, HEADER)
    view = cloud_to_grid(cloud)
    assert np.shares_memory(view, np.frombuffer(cloud.data, np.uint8))
    assert not np.shares_memory(cloud_to_grid(cloud, copy=True),
                                np.frombuffer(cloud.data, np.uint8))
    assert cloud_to_grid(cloud, np.float64).dtype == np.float64
    # a foreign publisher's partial NaN: fixed in a copy, the message left as it came
    raw = np.frombuffer(cloud.data, np.float32).copy()
    raw[0] = np.nan
    cloud.data = array.array('B', raw.tobytes())
    fixed = cloud_to_grid(cloud)
    assert np.isnan(fixed[0, 0]).all() and not np.shares_memory(
        fixed, np.frombuffer(cloud.data, np.uint8))
    assert np.isfinite(np.frombuffer(cloud.data, np.float32)[1])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 200), st.data())
def test_plan_round_trip_is_bit_exact(n, data):
    plan = empty_plan(n)
    for name in ('x', 'y', 'z', 'nx', 'ny', 'nz', 'tx', 'ty', 'tz'):
        plan[name] = data.draw(hnp.arrays(np.float32, n, elements=finite_f32))
    plan['layer'] = data.draw(hnp.arrays(np.uint16, n))
    plan['bead'] = data.draw(hnp.arrays(np.uint16, n))
    plan['kind'] = data.draw(hnp.arrays(np.uint8, n, elements=st.integers(0, 3)))
    # the contract's t: >= 0 and strictly increasing within a layer (here: throughout)
    steps = data.draw(hnp.arrays(np.float64, n, elements=st.floats(1e-3, 1e3)))
    plan['t'] = np.cumsum(steps)
    cloud = plan_to_cloud(plan, HEADER)
    assert [f.name for f in cloud.fields] == list(PLAN_DTYPE.names)
    back = cloud_to_plan(cloud)
    assert back.dtype == PLAN_DTYPE
    for name in PLAN_DTYPE.names:
        assert back[name].tobytes() == plan[name].tobytes(), name


@pytest.mark.parametrize('field, value, message', [
    ('t', -1.0, r"field 't' = -1.0 is negative at point 3"),
    ('t', 0.25, r"field 't' not strictly increasing at point 3 \(layer 1"),
    ('x', np.nan, r"field 'x' is not finite at point 3"),
    ('kind', 9, r"field 'kind' = 9 unknown at point 3"),
])
def test_plan_rules_are_checked_with_the_point(field, value, message):
    plan = empty_plan(6)
    plan['layer'] = 1
    plan['t'] = np.arange(6) * 0.5
    plan[field][3] = value
    with pytest.raises(ContractError, match=message):
        plan_to_cloud(plan, HEADER)
    plan = empty_plan(4)
    plan['layer'] = [0, 0, 1, 1]
    plan['t'] = [0.0, 1.0, 0.0, 1.0]          # t restarts at each layer
    plan_to_cloud(plan, HEADER)


def _foreign_cloud(values: np.ndarray, big_endian: bool, pad_fields: int, pad_rows: int
                   ) -> PointCloud2:
    """A grid cloud laid out by hand as another tool might: padding, big-endian, row padding."""
    rows, cols, _ = values.shape
    order = '>' if big_endian else '<'
    offsets = [0, 4 + pad_fields, 8 + 2 * pad_fields]
    point_step = offsets[-1] + 4 + pad_fields
    row_step = cols * point_step + pad_rows
    raw = np.full((rows, row_step), 0xAB, dtype=np.uint8)  # garbage in every padding byte
    for k, off in enumerate(offsets):
        b = values[..., k].astype(order + 'f4').view(np.uint8).reshape(rows, cols, 4)
        for c in range(cols):
            raw[:, c * point_step + off:c * point_step + off + 4] = b[:, c]
    fields = [PointField(name=n, offset=o, datatype=PointField.FLOAT32, count=1)
              for n, o in zip('xyz', offsets)]
    return PointCloud2(header=HEADER, height=rows, width=cols, fields=fields,
                       is_bigendian=big_endian, point_step=point_step, row_step=row_step,
                       data=array.array('B', raw.tobytes()), is_dense=True)


@pytest.mark.parametrize('big_endian', [False, True])
@pytest.mark.parametrize('pad_fields,pad_rows', [(0, 0), (4, 0), (3, 7), (0, 16)])
def test_foreign_layouts_decode_correctly(big_endian, pad_fields, pad_rows):
    rng = np.random.default_rng(7)
    values = rng.normal(size=(5, 7, 3)).astype(np.float32)
    back = cloud_to_grid(_foreign_cloud(values, big_endian, pad_fields, pad_rows), np.float32)
    assert np.array_equal(back, values)


def test_float64_and_extra_fields_are_accepted():
    dtype = np.dtype([('intensity', '>f4'), ('x', '>f8'), ('y', '>f8'), ('z', '>f8'),
                      ('ring', '>u2')])
    pts = np.zeros((3, 4), dtype=dtype)
    pts['x'] = np.arange(12).reshape(3, 4) * 0.1
    fields = [PointField(name='intensity', offset=0, datatype=PointField.FLOAT32, count=1),
              PointField(name='x', offset=4, datatype=PointField.FLOAT64, count=1),
              PointField(name='y', offset=12, datatype=PointField.FLOAT64, count=1),
              PointField(name='z', offset=20, datatype=PointField.FLOAT64, count=1),
              PointField(name='ring', offset=28, datatype=PointField.UINT16, count=1)]
    cloud = PointCloud2(height=3, width=4, fields=fields, is_bigendian=True, point_step=30,
                        row_step=120, data=array.array('B', pts.tobytes()), is_dense=True)
    grid = cloud_to_grid(cloud, np.float64)
    assert np.array_equal(grid[..., 0], pts['x'].astype(float))
    assert read_points(cloud)['ring'].dtype == np.dtype('=u2')
    cloud.fields[4].datatype = 42
    with pytest.raises(ContractError, match="field 4 'ring': unknown datatype 42"):
        read_points(cloud)


def _grid_cloud() -> PointCloud2:
    return grid_to_cloud(np.zeros((4, 5, 3)), HEADER)


@pytest.mark.parametrize('mutate,match', [
    (lambda c: setattr(c, 'fields', c.fields[:2]), "missing field 'z'"),
    (lambda c: setattr(c.fields[1], 'datatype', PointField.INT32),
     "field 'y': wrong datatype INT32"),
    (lambda c: setattr(c, 'data', c.data[:-1]), 'data length 239 does not match'),
    (lambda c: setattr(c, 'row_step', 10), 'row_step 10 is smaller'),
    (lambda c: setattr(c.fields[2], 'offset', 10), "field 2 'z': bytes 10..14 do not fit"),
    (lambda c: setattr(c.fields[2], 'datatype', 42), "field 'z': wrong datatype 42"),
    (lambda c: (setattr(c, 'height', 1), setattr(c, 'width', 20)), 'unorganized cloud'),
])
def test_malformed_grid_clouds_raise_contract_error(mutate, match):
    cloud = _grid_cloud()
    mutate(cloud)
    with pytest.raises(ContractError, match=match):
        cloud_to_grid(cloud)


def _valid_plan(n: int) -> np.ndarray:
    plan = empty_plan(n)
    plan['t'] = np.arange(n, dtype=float)
    return plan


def test_malformed_plans_raise_contract_error():
    plan = _valid_plan(4)
    plan['t'][2] = np.inf
    with pytest.raises(ContractError, match="'t' is not finite at point 2"):
        plan_to_cloud(plan, HEADER)
    cloud = plan_to_cloud(_valid_plan(4), HEADER)
    cloud.fields = [f for f in cloud.fields if f.name != 'kind']
    with pytest.raises(ContractError, match="missing field 'kind'"):
        cloud_to_plan(cloud)
    cloud = plan_to_cloud(_valid_plan(4), HEADER)
    next(f for f in cloud.fields if f.name == 'layer').datatype = PointField.FLOAT32
    with pytest.raises(ContractError, match="field 'layer': wrong datatype FLOAT32"):
        cloud_to_plan(cloud)
    with pytest.raises(ContractError, match='shape'):
        grid_to_cloud(np.zeros((4, 3)), HEADER)


def test_huge_finite_values_are_kept_and_infinities_become_missing():
    """Huge finite coordinates (3e38 + 3e38 overflows to inf: a check that summed the grid
    would call them missing) come back as they are; an inf coordinate makes its point
    missing."""
    grid = np.ones((3, 4, 3), dtype=np.float32)
    grid[0, 0] = [3e38, 3e38, 3e38]
    grid[2, 3] = [-3e38, 3e38, -3e38]
    back = cloud_to_grid(grid_to_cloud(grid, HEADER))
    assert back.tobytes() == grid.tobytes()
    assert grid_to_cloud(grid, HEADER).is_dense
    grid[1, 1, 2] = np.inf
    back = cloud_to_grid(grid_to_cloud(grid, HEADER))
    assert np.isnan(back[1, 1]).all()
    assert np.isfinite(np.delete(back.reshape(-1, 3), 5, 0)).all()


@pytest.mark.parametrize('dtype', [np.float32, np.float64])
def test_missing_point_kernel_matches_numpy(dtype):
    """The compiled one-pass count against numpy's per-coordinate tests, on points with every
    mix of finite, NaN, +-inf and huge finite coordinates."""
    rng = np.random.default_rng(7)
    values = np.array([1.0, -2.5, np.nan, np.inf, -np.inf, 3e38, -3e38], dtype=dtype)
    points = values[rng.integers(0, values.size, size=(5000, 3))]
    finite = np.isfinite(points).all(axis=1)
    all_nan = np.isnan(points).all(axis=1)
    assert count_missing(points.reshape(-1)) == ((~finite).sum(), (~finite & ~all_nan).sum())
    fixed = points.copy()
    set_missing_nan(fixed.reshape(-1))
    assert np.array_equal(fixed[finite], points[finite])
    assert np.isnan(fixed[~finite]).all()


@pytest.mark.parametrize('dtype', [np.float32, np.float64])
def test_fused_copy_kernel_matches_numpy(dtype):
    """The encoder's one-pass copy against numpy: float32 of every point, all NaN where a
    coordinate is not finite as float32 (a float64 beyond float32's range included), the
    count of those points."""
    rng = np.random.default_rng(8)
    values = np.array([1.0, -2.5, np.nan, np.inf, -np.inf, 3e38, -3e38], dtype=dtype)
    if dtype == np.float64:
        values = np.append(values, [1e39, -1e300])          # inf as float32: missing
    points = values[rng.integers(0, values.size, size=(5000, 3))]
    with np.errstate(over='ignore'):
        as32 = points.astype(np.float32)
    finite = np.isfinite(as32).all(axis=1)
    out = np.full(points.shape, 7.0, dtype=np.float32)
    assert copy_missing_nan(points.reshape(-1), out.reshape(-1)) == (~finite).sum() > 0
    assert np.array_equal(out[finite], as32[finite]) and np.isnan(out[~finite]).all()


def test_encoder_buffer_is_the_message_data():
    """One copy on the way out: the message keeps the array.array the encoder filled (the
    generated setter copies any array it is given unless the message checks its fields)."""
    grid = np.arange(24, dtype=np.float32).reshape(2, 4, 3)
    cloud = grid_to_cloud(grid, HEADER)
    data = cloud.data
    assert cloud.data is data and bytes(data) == grid.tobytes()
    view = cloud_to_grid(cloud)
    view[0, 0, 0] = 99.0
    assert np.frombuffer(cloud.data, np.float32)[0] == 99.0


def test_large_grids_checked_in_two_halves_as_in_one():
    """Above 250 000 points the encoder's copy and the missing-point count run in two halves at
    once: a partial-NaN point in either half is found and fixed (a float64 grid's too), the
    decoder copies a grid without one not at all."""
    rng = np.random.default_rng(9)
    grid = rng.normal(size=(600, 500, 3)).astype(np.float32)
    assert grid_to_cloud(grid, HEADER).is_dense
    view = cloud_to_grid(grid_to_cloud(grid, HEADER))
    assert not view.flags.owndata and np.array_equal(view, grid)
    wide = grid.astype(np.float64)                     # read as it is, cast in the pass
    wide.reshape(-1, 3)[299_990, 0] = 1e39            # beyond float32: missing
    cloud = grid_to_cloud(wide, HEADER)
    back = cloud_to_grid(cloud)
    assert not cloud.is_dense and np.isnan(back.reshape(-1, 3)[299_990]).all()
    assert np.array_equal(np.delete(back.reshape(-1, 3), 299_990, 0),
                          np.delete(grid.reshape(-1, 3), 299_990, 0))
    for flat_index in (7, 299_993):                    # one point in each half
        g = grid.copy()
        g.reshape(-1, 3)[flat_index, 1] = np.inf
        cloud = grid_to_cloud(g, HEADER)
        assert not cloud.is_dense
        back = cloud_to_grid(cloud)
        assert np.isnan(back.reshape(-1, 3)[flat_index]).all()
        assert np.isfinite(np.delete(back.reshape(-1, 3), flat_index, 0)).all()
        # a foreign encoder's partial NaN is fixed on the way in as well
        raw = PointCloud2(header=HEADER, height=600, width=500, fields=cloud.fields,
                          point_step=12, row_step=6000, is_dense=False)
        raw.data = array.array('B', g.tobytes())
        fixed = cloud_to_grid(raw)
        assert np.isnan(fixed.reshape(-1, 3)[flat_index]).all() and fixed.flags.owndata


def _serialized(cloud) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(cloud)


def test_a_serialized_cloud_reads_back_as_the_message_rclpy_would_give():
    from rclpy.serialization import deserialize_message
    rng = np.random.default_rng(3)
    grid = rng.normal(size=(4, 5, 3)).astype(np.float32)
    grid[1, 2] = np.nan
    raw = _serialized(grid_to_cloud(grid, Header(frame_id='roboturb_base')))
    ours, theirs = cloud_from_serialized(raw, 100), deserialize_message(raw, PointCloud2)
    assert ours == theirs
    # an empty cloud keeps its fields (the reader reads them whatever the point count)
    empty = PointCloud2(header=Header(frame_id='roboturb_base'), fields=theirs.fields,
                        point_step=theirs.point_step)
    raw = _serialized(empty)
    assert cloud_from_serialized(raw, 100) == deserialize_message(raw, PointCloud2)


def test_a_serialized_cloud_above_the_limit_or_cut_short_is_refused_by_its_header():
    raw = _serialized(grid_to_cloud(np.zeros((10, 10, 3), np.float32), Header()))
    with pytest.raises(ContractError, match='10 x 10 = 100 points is above the limit of 99'):
        cloud_from_serialized(raw, 99)
    with pytest.raises(ContractError):
        cloud_from_serialized(raw[:len(raw) // 2], 100)
