"""Vectorized sensor_msgs/PointCloud2 <-> numpy structured arrays.

Decoding honours ``point_step``, ``row_step``, each field's ``offset``, ``datatype`` and ``count``
and ``is_bigendian``, so clouds written by other tools (padding between fields, padded rows,
big-endian data) decode correctly. Arrays are shaped (height, width) = (rows, cols): the
sensor_msgs_py helpers reshape organized clouds as (width, height), which we do not follow.
"""

from __future__ import annotations

import array
import sys
from typing import Iterable, Sequence

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from .cdr import CDRReader
from .errors import ContractError

# PointField.datatype -> numpy scalar type (native byte order applied later).
DATATYPE_TO_NUMPY: dict[int, np.dtype] = {
    PointField.INT8: np.dtype(np.int8),
    PointField.UINT8: np.dtype(np.uint8),
    PointField.INT16: np.dtype(np.int16),
    PointField.UINT16: np.dtype(np.uint16),
    PointField.INT32: np.dtype(np.int32),
    PointField.UINT32: np.dtype(np.uint32),
    PointField.FLOAT32: np.dtype(np.float32),
    PointField.FLOAT64: np.dtype(np.float64),
}
NUMPY_TO_DATATYPE: dict[np.dtype, int] = {v: k for k, v in DATATYPE_TO_NUMPY.items()}
DATATYPE_NAMES: dict[int, str] = {
    PointField.INT8: 'INT8', PointField.UINT8: 'UINT8', PointField.INT16: 'INT16',
    PointField.UINT16: 'UINT16', PointField.INT32: 'INT32', PointField.UINT32: 'UINT32',
    PointField.FLOAT32: 'FLOAT32', PointField.FLOAT64: 'FLOAT64',
}


def cloud_dtype(fields: Sequence[PointField], point_step: int, is_bigendian: bool) -> np.dtype:
    """Structured dtype describing one point of a cloud with these fields (raises ContractError).

    Field bytes are validated against ``point_step``; the dtype's itemsize is ``point_step``.
    """
    if point_step <= 0:
        raise ContractError(f'point_step must be positive, got {point_step}')
    order = '>' if is_bigendian else '<'
    names, formats, offsets = [], [], []
    for i, f in enumerate(fields):
        if f.datatype not in DATATYPE_TO_NUMPY:
            raise ContractError(f"field {i} '{f.name}': unknown datatype {f.datatype}")
        if f.name in names:
            raise ContractError(f"field {i} '{f.name}': duplicate field name")
        if f.count < 1:
            raise ContractError(f"field {i} '{f.name}': count must be >= 1, got {f.count}")
        base = DATATYPE_TO_NUMPY[f.datatype].newbyteorder(order)
        fmt = base if f.count == 1 else np.dtype((base, (f.count,)))
        if f.offset < 0 or f.offset + fmt.itemsize > point_step:
            raise ContractError(
                f"field {i} '{f.name}': bytes {f.offset}..{f.offset + fmt.itemsize} do not fit "
                f'in point_step {point_step}')
        names.append(f.name)
        formats.append(fmt)
        offsets.append(f.offset)
    return np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                     'itemsize': point_step})


def read_points(cloud: PointCloud2) -> np.ndarray:
    """Decode every field of a cloud into a native-endian structured array (height, width).

    Raises ContractError when the data length does not match ``height * row_step`` or a row does
    not hold ``width * point_step`` bytes.
    """
    height, width = int(cloud.height), int(cloud.width)
    point_step, row_step = int(cloud.point_step), int(cloud.row_step)
    dtype = cloud_dtype(cloud.fields, point_step, bool(cloud.is_bigendian))
    if row_step < width * point_step:
        raise ContractError(
            f'row_step {row_step} is smaller than width*point_step = {width}*{point_step}')
    data = np.frombuffer(cloud.data, dtype=np.uint8)
    if data.size != height * row_step:
        raise ContractError(
            f'data length {data.size} does not match height*row_step = {height}*{row_step} '
            f'(width*height*point_step = {width * height * point_step})')
    if height == 0 or width == 0:
        return np.zeros((height, width), dtype=_native(dtype))
    rows = data.reshape(height, row_step)
    if row_step != width * point_step:
        rows = np.ascontiguousarray(rows[:, :width * point_step])
    points = rows.reshape(-1).view(dtype).reshape(height, width)
    return points.astype(_native(dtype))


def _native(dtype: np.dtype) -> np.dtype:
    """The same structured layout with every field in native byte order."""
    return np.dtype({'names': dtype.names,
                     'formats': [_native_scalar(dtype.fields[n][0]) for n in dtype.names],
                     'offsets': [dtype.fields[n][1] for n in dtype.names],
                     'itemsize': dtype.itemsize})


def _native_scalar(fmt: np.dtype) -> np.dtype:
    if fmt.subdtype is not None:
        base, shape = fmt.subdtype
        return np.dtype((base.newbyteorder('='), shape))
    return fmt.newbyteorder('=')


def fields_for_dtype(dtype: np.dtype) -> list[PointField]:
    """PointFields describing a (native-endian) structured dtype; raises for unsupported types."""
    out = []
    for name in dtype.names:
        fmt, offset = dtype.fields[name][:2]
        count = 1
        if fmt.subdtype is not None:
            fmt, shape = fmt.subdtype
            count = int(np.prod(shape))
        key = fmt.newbyteorder('=')
        if key not in NUMPY_TO_DATATYPE:
            raise ContractError(f"field '{name}': numpy type {fmt} has no PointField datatype")
        out.append(PointField(name=name, offset=int(offset), datatype=NUMPY_TO_DATATYPE[key],
                              count=count))
    return out


def create_cloud(header: Header, points: np.ndarray, is_dense: bool) -> PointCloud2:
    """Encode a structured array of shape (height, width) or (n,) into a PointCloud2.

    The cloud's point layout is the array's dtype (offsets, itemsize), little or native endian.
    """
    if points.dtype.names is None:
        raise ContractError('points must be a structured array with named fields')
    if points.ndim == 1:
        points = points.reshape(1, -1)
    if points.ndim != 2:
        raise ContractError(f'points must have shape (height, width), got {points.shape}')
    height, width = points.shape
    buf = array.array('B')
    buf.frombytes(np.ascontiguousarray(points).reshape(-1).view(np.uint8))
    return cloud_with_data(header, height, width, points.dtype, buf, is_dense)


def cloud_with_data(header: Header, height: int, width: int, dtype: np.dtype,
                    data: array.array, is_dense: bool) -> PointCloud2:
    """A PointCloud2 of height x width points of the structured ``dtype`` whose data is
    ``data`` itself (array.array of type code 'B', height * width * itemsize bytes, not copied).
    """
    if data.typecode != 'B' or len(data) != height * width * dtype.itemsize:
        raise ContractError(f'data must be array.array of type B, {height} x {width} x '
                            f'{dtype.itemsize} bytes, got {data.typecode!r}, {len(data)} bytes')
    cloud = PointCloud2(
        header=header, height=height, width=width, fields=fields_for_dtype(dtype),
        is_bigendian=sys.byteorder == 'big', point_step=dtype.itemsize,
        row_step=dtype.itemsize * width, is_dense=bool(is_dense), check_fields=True)
    # Set after construction: the constructor copies `data` element by element, and without
    # check_fields the setter copies an array.array again (array.array('B', value)); with it,
    # an array of type code 'B' is kept as it is.
    cloud.data = data
    return cloud


def is_packed_xyz32(cloud: PointCloud2) -> bool:
    """True when the cloud is exactly native float32 x, y, z at 0, 4, 8, no padding, full data."""
    f = cloud.fields
    return (len(f) == 3 and [x.name for x in f] == ['x', 'y', 'z']
            and all(x.datatype == PointField.FLOAT32 and x.count == 1 for x in f)
            and [x.offset for x in f] == [0, 4, 8] and cloud.point_step == 12
            and cloud.row_step == 12 * cloud.width
            and len(cloud.data) == 12 * cloud.width * cloud.height
            and bool(cloud.is_bigendian) == (sys.byteorder == 'big'))


def require_fields(cloud: PointCloud2, spec: Iterable[tuple[str, Sequence[int]]]) -> None:
    """Raise ContractError unless each (name, allowed datatypes) field is present with one."""
    by_name = {f.name: f for f in cloud.fields}
    for name, allowed in spec:
        if name not in by_name:
            raise ContractError(
                f"missing field '{name}' (cloud has {', '.join(by_name) or 'no fields'})")
        f = by_name[name]
        if f.datatype not in allowed or f.count != 1:
            want = ' or '.join(DATATYPE_NAMES[a] for a in allowed)
            got = DATATYPE_NAMES.get(f.datatype, str(f.datatype))
            raise ContractError(
                f"field '{name}': wrong datatype {got} (count {f.count}); expected {want}")


def require_frame(cloud: PointCloud2, what: str, frame: str = 'roboturb_base') -> None:
    """Raise ContractError unless the cloud is expressed in ``frame`` (the contract's base)."""
    if cloud.header.frame_id != frame:
        raise ContractError(f"header.frame_id is '{cloud.header.frame_id}', the {what} must be "
                            f"in '{frame}'")


def cloud_from_serialized(raw: bytes, max_points: int, what: str = 'cloud') -> PointCloud2:
    """A serialized PointCloud2 (a raw subscription's bytes) as a message, its size checked
    before its data is copied: a cloud of more than ``max_points`` points is refused from its
    header (height, width) and data length, in microseconds, whatever its size on the wire.
    The data is copied once into the message's array.array (no per-element decoding).
    """
    from builtin_interfaces.msg import Time
    r = CDRReader(raw, f'serialized {what}')
    stamp = Time(sec=r.i32(), nanosec=r.u32())
    header = Header(stamp=stamp, frame_id=r.string())
    height, width = r.u32(), r.u32()
    if height * width > max_points:
        raise ContractError(f'{what} of {height} x {width} = {height * width} points is above '
                            f'the limit of {max_points} points')
    fields = []
    for _ in range(r.u32()):
        if len(fields) == 64:
            raise ContractError(f'{what}: more than 64 point fields')
        name, offset, datatype, count = r.string(), r.u32(), r.u8(), r.u32()
        fields.append(PointField(name=name, offset=offset, datatype=datatype, count=count))
    is_bigendian = bool(r.u8())
    point_step, row_step = r.u32(), r.u32()
    length = r.peek_octets_length()
    if length > max(row_step, 1) * height or length > max_points * max(point_step, 1):
        raise ContractError(f'{what}: data of {length} bytes for {height} rows of {row_step} '
                            'bytes')
    data = array.array('B')
    data.frombytes(r.octets())
    is_dense = bool(r.u8())
    cloud = PointCloud2(header=header, height=height, width=width, fields=fields,
                        is_bigendian=is_bigendian, point_step=point_step, row_step=row_step,
                        is_dense=is_dense, check_fields=True)
    cloud.data = data
    return cloud
