"""Readers of scanner point-cloud files: PLY (ascii, binary little and big endian), PCD (ascii,
binary) and XYZ/CSV text; each returns the points (N, 3) in metres as float64.

Only numpy: these formats are simple enough that a heavy dependency (open3d, pcl) would not
earn its place. A malformed file raises :class:`ScanFileError` naming the file and the line,
byte offset or field that is wrong. No ROS imports.
"""

from __future__ import annotations

from pathlib import Path
from typing import Union

import numpy as np

from roboturb_msgs_py.layout import MAX_CLOUD_POINTS

PathLike = Union[str, Path]
CLOUD_SUFFIXES = ('.ply', '.pcd', '.xyz', '.txt', '.csv')


class ScanFileError(ValueError):
    """A scan file cannot be read; the message names the file and where it is wrong."""


_PLY_TYPES = {'char': 'i1', 'int8': 'i1', 'uchar': 'u1', 'uint8': 'u1', 'short': 'i2',
              'int16': 'i2', 'ushort': 'u2', 'uint16': 'u2', 'int': 'i4', 'int32': 'i4',
              'uint': 'u4', 'uint32': 'u4', 'float': 'f4', 'float32': 'f4', 'double': 'f8',
              'float64': 'f8'}


def read_cloud(path: PathLike) -> np.ndarray:
    """Points (N, 3) of a PLY, PCD or XYZ/CSV file, chosen by its suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        raise ScanFileError(f'{path}: unsupported cloud format {suffix!r} '
                            f'(supported: {", ".join(CLOUD_SUFFIXES)})')
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ScanFileError(f'{path}: cannot be read: {e.strerror}') from None
    reader = {'.ply': _read_ply, '.pcd': _read_pcd}.get(suffix, _read_xyz)
    points = reader(path, data)
    if len(points) > MAX_CLOUD_POINTS:
        raise ScanFileError(f'{path}: {len(points)} points, above the limit of '
                            f'{MAX_CLOUD_POINTS}')
    return points


def _header_lines(path: Path, data: bytes, end_marker: bytes, first: bytes
                  ) -> tuple[list[str], int]:
    """Header lines up to and including ``end_marker`` and the byte offset after it."""
    if not data.startswith(first):
        raise ScanFileError(f'{path}: byte 0: not a {first.decode().strip()} file')
    lines, pos = [], 0
    while True:
        nl = data.find(b'\n', pos)
        if nl < 0:
            raise ScanFileError(f'{path}: header has no {end_marker.decode()!r} line')
        line = data[pos:nl].decode('ascii', 'replace').strip()
        lines.append(line)
        pos = nl + 1
        if line.startswith(end_marker.decode()):
            return lines, pos


def _read_ply(path: Path, data: bytes) -> np.ndarray:
    lines, body = _header_lines(path, data, b'end_header', b'ply')
    fmt, vertex_count, props, element = None, None, [], None
    elements: list[tuple[str, int, list]] = []
    for k, line in enumerate(lines[1:], start=2):
        words = line.split()
        if not words or words[0] in ('comment', 'obj_info', 'end_header'):
            continue
        if words[0] == 'format':
            if len(words) < 2 or words[1] not in ('ascii', 'binary_little_endian',
                                                   'binary_big_endian'):
                raise ScanFileError(f'{path}: line {k}: unknown PLY format {line!r}')
            fmt = words[1]
        elif words[0] == 'element':
            if len(words) != 3 or not words[2].isdigit():
                raise ScanFileError(f'{path}: line {k}: bad element line {line!r}')
            element = (words[1], int(words[2]), [])
            elements.append(element)
        elif words[0] == 'property':
            if element is None:
                raise ScanFileError(f'{path}: line {k}: property before any element')
            if words[1] == 'list':
                if element[0] == 'vertex':
                    raise ScanFileError(f'{path}: line {k}: list property in vertex element')
                element[2].append(('list', words[2], words[3], words[4]))
            elif len(words) != 3 or words[1] not in _PLY_TYPES:
                raise ScanFileError(f'{path}: line {k}: bad property {line!r}')
            else:
                element[2].append((words[2], _PLY_TYPES[words[1]]))
        else:
            raise ScanFileError(f'{path}: line {k}: unexpected header line {line!r}')
    if fmt is None:
        raise ScanFileError(f'{path}: no format line in the header')
    if not elements or elements[0][0] != 'vertex':
        raise ScanFileError(f'{path}: the first element must be vertex')
    _, vertex_count, props = elements[0]
    names = [p[0] for p in props]
    missing = [c for c in 'xyz' if c not in names]
    if missing:
        raise ScanFileError(f'{path}: vertex element lacks properties {missing}')
    if fmt == 'ascii':
        return _ascii_columns(path, data[body:], vertex_count, len(names),
                              [names.index(c) for c in 'xyz'], first_line=len(lines) + 1)
    order = '<' if fmt == 'binary_little_endian' else '>'
    dtype = np.dtype([(n, order + t) for n, t in props])
    need = vertex_count * dtype.itemsize
    if len(data) - body < need:
        raise ScanFileError(f'{path}: byte {len(data)}: file ends inside the vertex data '
                            f'({vertex_count} vertices of {dtype.itemsize} bytes from byte '
                            f'{body})')
    v = np.frombuffer(data, dtype=dtype, count=vertex_count, offset=body)
    return _finite(path, np.column_stack([v[c].astype(np.float64) for c in 'xyz']))


def _read_pcd(path: Path, data: bytes) -> np.ndarray:
    lines, body = _header_lines(path, data, b'DATA', b'#') if data.startswith(b'#') else \
        _header_lines(path, data, b'DATA', b'VERSION')
    head: dict[str, list[str]] = {}
    for k, line in enumerate(lines, start=1):
        words = line.split()
        if words and not words[0].startswith('#'):
            head[words[0].upper()] = words[1:]
    for key in ('FIELDS', 'SIZE', 'TYPE', 'POINTS', 'DATA'):
        if key not in head:
            raise ScanFileError(f'{path}: PCD header lacks {key}')
    fields, sizes, types = head['FIELDS'], head['SIZE'], head['TYPE']
    counts = head.get('COUNT', ['1'] * len(fields))
    if not (len(fields) == len(sizes) == len(types) == len(counts)):
        raise ScanFileError(f'{path}: PCD FIELDS, SIZE, TYPE and COUNT differ in length')
    missing = [c for c in 'xyz' if c not in fields]
    if missing:
        raise ScanFileError(f'{path}: PCD FIELDS lacks {missing}')
    try:
        n = int(head['POINTS'][0])
        spec = [(f, {'F': 'f', 'I': 'i', 'U': 'u'}[t.upper()] + s, int(c))
                for f, s, t, c in zip(fields, sizes, types, counts)]
    except (ValueError, KeyError, IndexError):
        raise ScanFileError(f'{path}: bad PCD SIZE/TYPE/COUNT/POINTS values') from None
    kind = head['DATA'][0].lower() if head['DATA'] else ''
    if kind == 'ascii':
        columns = []
        col = 0
        for f, _, c in spec:
            columns.append((f, col))
            col += c
        index = {f: i for f, i in columns}
        return _ascii_columns(path, data[body:], n, col, [index[c] for c in 'xyz'],
                              first_line=len(lines) + 1)
    if kind != 'binary':
        raise ScanFileError(f'{path}: PCD DATA {kind!r} not supported (ascii or binary)')
    dtype = np.dtype([(f, '<' + t, (c,)) if c > 1 else (f, '<' + t) for f, t, c in spec])
    need = n * dtype.itemsize
    if len(data) - body < need:
        raise ScanFileError(f'{path}: byte {len(data)}: file ends inside the point data '
                            f'({n} points of {dtype.itemsize} bytes from byte {body})')
    v = np.frombuffer(data, dtype=dtype, count=n, offset=body)
    return _finite(path, np.column_stack([v[c].astype(np.float64) for c in 'xyz']))


def _ascii_columns(path: Path, text: bytes, n: int, ncols: int, xyz: list[int],
                   first_line: int) -> np.ndarray:
    rows = text.split(b'\n')
    rows = [r for r in rows[:n + 1] if r.strip()][:n]
    if len(rows) < n:
        raise ScanFileError(f'{path}: line {first_line + len(rows)}: file ends after '
                            f'{len(rows)} of {n} points')
    try:
        a = np.array(b' '.join(rows).split(), dtype=np.float64)
    except ValueError:
        for k, r in enumerate(rows):
            try:
                [float(w) for w in r.split()]
            except ValueError:
                raise ScanFileError(f'{path}: line {first_line + k}: not numbers: '
                                    f'{r.decode(errors="replace")[:60]!r}') from None
        raise
    if a.size != n * ncols:
        for k, r in enumerate(rows):
            if len(r.split()) != ncols:
                raise ScanFileError(f'{path}: line {first_line + k}: {len(r.split())} values, '
                                    f'expected {ncols}')
    return _finite(path, a.reshape(n, ncols)[:, xyz])


def _read_xyz(path: Path, data: bytes) -> np.ndarray:
    """X y z per line (spaces, tabs or commas; '#' comments; an optional header line)."""
    text = data.decode('utf-8', 'replace').replace(',', ' ').replace('\t', ' ')
    lines = text.split('\n')
    start = 0
    first = next((k for k, ln in enumerate(lines) if ln.strip() and
                  not ln.lstrip().startswith('#')), None)
    if first is None:
        raise ScanFileError(f'{path}: no points')
    words = lines[first].split()
    try:
        [float(w) for w in words[:3]]
        start = first
    except ValueError:
        names = [w.lower() for w in words]
        if names[:3] != ['x', 'y', 'z']:
            raise ScanFileError(f'{path}: line {first + 1}: header must begin x y z, got '
                                f'{lines[first].strip()[:60]!r}') from None
        start = first + 1
    body = [ln for ln in lines[start:] if ln.strip() and not ln.lstrip().startswith('#')]
    try:
        pts = np.array([ln.split()[:3] for ln in body], dtype=np.float64)
    except ValueError:
        for k, ln in enumerate(lines[start:], start=start + 1):
            w = ln.split()
            if not ln.strip() or ln.lstrip().startswith('#'):
                continue
            try:
                if len(w) < 3:
                    raise ValueError
                [float(x) for x in w[:3]]
            except ValueError:
                raise ScanFileError(f'{path}: line {k}: expected x y z numbers, got '
                                    f'{ln.strip()[:60]!r}') from None
        raise
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) == 0:
        raise ScanFileError(f'{path}: no points')
    return _finite(path, pts)


def _finite(path: Path, pts: np.ndarray) -> np.ndarray:
    bad = np.flatnonzero(~np.isfinite(pts).all(axis=1))
    if bad.size:
        raise ScanFileError(f'{path}: point {bad[0]} is not finite ({pts[bad[0]].tolist()})')
    if len(pts) == 0:
        raise ScanFileError(f'{path}: no points')
    return pts


def write_ply(path: PathLike, points: np.ndarray, binary: str = 'binary_little_endian') -> None:
    """Write points (N, 3) as PLY: 'ascii', 'binary_little_endian' or 'binary_big_endian'."""
    points = np.asarray(points, dtype=np.float64)
    head = (f'ply\nformat {binary} 1.0\ncomment roboturb scan\nelement vertex {len(points)}\n'
            'property double x\nproperty double y\nproperty double z\nend_header\n').encode()
    if binary == 'ascii':
        body = '\n'.join(' '.join(f'{v:.9g}' for v in p) for p in points).encode() + b'\n'
    else:
        body = points.astype('<f8' if binary == 'binary_little_endian' else '>f8').tobytes()
    Path(path).write_bytes(head + body)


def write_pcd(path: PathLike, points: np.ndarray, binary: bool = True) -> None:
    """Write points (N, 3) as PCD (float32 x y z), binary or ascii."""
    points = np.asarray(points, dtype=np.float64)
    head = ('# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\n'
            'SIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n'
            f'WIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {len(points)}\n'
            f'DATA {"binary" if binary else "ascii"}\n').encode()
    if binary:
        body = points.astype('<f4').tobytes()
    else:
        body = '\n'.join(' '.join(f'{v:.9g}' for v in p) for p in points).encode() + b'\n'
    Path(path).write_bytes(head + body)
