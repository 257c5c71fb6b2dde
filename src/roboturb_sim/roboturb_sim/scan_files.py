"""Readers of scanner point-cloud files: PLY (ascii, binary little and big endian), PCD (ascii,
binary) and XYZ/CSV text; each returns the points (N, 3) in metres as float64.

Only numpy: these formats are simple enough that a heavy dependency (open3d, pcl) would not
earn its place. Sizes and counts are checked before the data is read (bounded time and
memory). A malformed file raises :class:`ScanFileError` naming the file and the line, byte
offset or field that is wrong. No ROS imports.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Union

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


MAX_TEXT_BYTES = 128 * 2 ** 20     # a text scan (ASCII PLY/PCD, XYZ, CSV): ~4 M points
HEADER_BYTES = 64 * 1024          # a PLY or PCD header ends within this


def read_cloud(path: PathLike) -> np.ndarray:
    """Points (N, 3) of a PLY, PCD or XYZ/CSV file, chosen by its suffix.

    Bounded before anything is read: the file's size (stat) and the header's point count are
    checked first (at most MAX_CLOUD_POINTS points, MAX_TEXT_BYTES of text), a binary body is
    read with its exact length, and text is parsed by numpy in one pass; an empty, truncated
    or corrupt file is refused with its name and the reason.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        raise ScanFileError(f'{path}: unsupported cloud format {suffix!r} '
                            f'(supported: {", ".join(CLOUD_SUFFIXES)})')
    size, head = _size_and_head(path)
    if suffix == '.ply':
        return _ply_layout(path, head).read(path, size)
    if suffix == '.pcd':
        return _pcd_layout(path, head).read(path, size)
    text = _read_text(path, 0, size)
    return _read_xyz(path, text)


def _size_and_head(path: Path) -> tuple[int, bytes]:
    """The file's size and its first HEADER_BYTES (ScanFileError if unreadable or empty)."""
    try:
        size = path.stat().st_size
        with open(path, 'rb') as f:
            head = f.read(HEADER_BYTES)
    except OSError as e:
        raise ScanFileError(f'{path}: cannot be read: {e.strerror}') from None
    if size == 0:
        raise ScanFileError(f'{path}: empty file')
    return size, head


def check_scan_file(path: PathLike) -> None:
    """Raise ScanFileError if a scan file is empty, has a bad PLY/PCD header, too many points
    or a body shorter than its header says, or is a text file above MAX_TEXT_BYTES: what can be
    checked without reading the points.
    """
    path = Path(path)
    size, head = _size_and_head(path)
    suffix = path.suffix.lower()
    if suffix == '.ply':
        _ply_layout(path, head).check(path, size)
    elif suffix == '.pcd':
        _pcd_layout(path, head).check(path, size)
    elif size > MAX_TEXT_BYTES:
        _read_text(path, 0, size)


def _read_text(path: Path, offset: int, size: int) -> bytes:
    """Bytes ``offset``.. of a text file of ``size`` bytes, refused above MAX_TEXT_BYTES."""
    if size - offset > MAX_TEXT_BYTES:
        raise ScanFileError(f'{path}: {size - offset} bytes of text, above the '
                            f'{MAX_TEXT_BYTES // 2 ** 20} MiB a text scan may have (write '
                            'large scans as binary PLY or PCD)')
    with open(path, 'rb') as f:
        f.seek(offset)
        return f.read()


def _check_count(path: Path, count: int) -> None:
    if count > MAX_CLOUD_POINTS:
        raise ScanFileError(f'{path}: {count} points, above the limit of '
                            f'{MAX_CLOUD_POINTS}')


def _header_lines(path: Path, data: bytes, end_marker: bytes, first: bytes
                  ) -> tuple[list[str], int]:
    """Header lines up to and including ``end_marker`` and the byte offset after it."""
    if not data.startswith(first):
        raise ScanFileError(f'{path}: byte 0: not a {first.decode().strip()} file')
    lines, pos = [], 0
    while True:
        nl = data.find(b'\n', pos)
        if nl < 0:
            raise ScanFileError(f'{path}: header has no {end_marker.decode()!r} line in its '
                                f'first {len(data)} bytes')
        line = data[pos:nl].decode('ascii', 'replace').strip()
        lines.append(line)
        pos = nl + 1
        if line.startswith(end_marker.decode()):
            return lines, pos


@dataclass
class _Layout:
    """Where a PLY or PCD file's points are: ``count`` points from byte ``body``, as binary
    records of ``dtype`` or as text lines of ``columns`` numbers (x, y, z at ``xyz``).
    """

    count: int
    body: int
    dtype: Optional[np.dtype] = None
    columns: int = 0
    xyz: tuple = ()
    first_line: int = 0

    def check(self, path: Path, size: int) -> None:
        """Raise ScanFileError for too many points, a binary body shorter than the header
        says or a text body above MAX_TEXT_BYTES (from the header and the file's size).
        """
        _check_count(path, self.count)
        if self.dtype is None:
            if size - self.body > MAX_TEXT_BYTES:
                _read_text(path, self.body, size)
            return
        need = self.count * self.dtype.itemsize
        if size - self.body < need:
            raise ScanFileError(f'{path}: byte {size}: file ends inside the point data '
                                f'({self.count} points of {self.dtype.itemsize} bytes from byte '
                                f'{self.body})')

    def read(self, path: Path, size: int) -> np.ndarray:
        self.check(path, size)
        if self.dtype is None:
            return _ascii_columns(path, _read_text(path, self.body, size), self.count,
                                  self.columns, list(self.xyz), self.first_line)
        v = np.fromfile(path, dtype=self.dtype, count=self.count, offset=self.body)
        return _finite(path, np.column_stack([v[c].astype(np.float64) for c in 'xyz']))


def _ply_layout(path: Path, data: bytes) -> _Layout:  # noqa: C901 - one case per header line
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
        return _Layout(vertex_count, body, columns=len(names),
                       xyz=tuple(names.index(c) for c in 'xyz'), first_line=len(lines) + 1)
    order = '<' if fmt == 'binary_little_endian' else '>'
    return _Layout(vertex_count, body, np.dtype([(n, order + t) for n, t in props]))


def _pcd_layout(path: Path, data: bytes) -> _Layout:
    lines, body = _header_lines(path, data, b'DATA', b'#') if data.startswith(b'#') else \
        _header_lines(path, data, b'DATA', b'VERSION')
    head: dict[str, list[str]] = {}
    for line in lines:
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
        if n < 0 or any(c < 1 or c > 1024 for _, _, c in spec):
            raise ValueError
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
        return _Layout(n, body, columns=col, xyz=tuple(index[c] for c in 'xyz'),
                       first_line=len(lines) + 1)
    if kind != 'binary':
        raise ScanFileError(f'{path}: PCD DATA {kind!r} not supported (ascii or binary)')
    try:
        dtype = np.dtype([(f, '<' + t, (c,)) if c > 1 else (f, '<' + t) for f, t, c in spec])
    except TypeError:
        raise ScanFileError(f'{path}: bad PCD SIZE/TYPE values') from None
    return _Layout(n, body, dtype)


def _parse_numbers(text: bytes) -> Optional[np.ndarray]:
    """Every whitespace-separated number of ``text`` (one pass in C), or None if some word is
    not a number.
    """
    try:
        return np.fromstring(text, dtype=np.float64, sep=' ')
    except ValueError:
        return None


def _ascii_columns(path: Path, text: bytes, n: int, ncols: int, xyz: list[int],
                   first_line: int) -> np.ndarray:
    """The x, y, z columns of the first ``n`` lines of ``ncols`` numbers (a PLY or PCD body;
    other elements may follow).
    """
    ends = np.flatnonzero(np.frombuffer(text, dtype=np.uint8) == 10)
    if len(ends) >= n and n > 0:
        text = text[:ends[n - 1] + 1]
    a = _parse_numbers(text)
    if a is None or a.size != n * ncols:
        _bad_line(path, text, ncols, first_line, n)
    return _finite(path, a.reshape(n, ncols)[:, xyz])


def _bad_line(path: Path, text: bytes, ncols: Optional[int], first_line: int,
              n: Optional[int] = None) -> None:
    """Raise ScanFileError naming the first line that is not ``ncols`` numbers (or where the
    file ends short of ``n`` points): the slow path, taken only for a file that is wrong.
    """
    rows = 0
    for k, r in enumerate(text.split(b'\n')):
        words = r.split()
        if not words or words[0].startswith(b'#'):
            continue
        try:
            [float(w) for w in words]
        except ValueError:
            raise ScanFileError(f'{path}: line {first_line + k}: not numbers: '
                                f'{r.decode(errors="replace")[:60]!r}') from None
        if ncols is not None and len(words) != ncols:
            raise ScanFileError(f'{path}: line {first_line + k}: {len(words)} values, '
                                f'expected {ncols}')
        rows += 1
    if n is not None and rows < n:
        raise ScanFileError(f'{path}: line {first_line + rows}: file ends after {rows} of {n} '
                            'points')
    raise ScanFileError(f'{path}: the points could not be read')


def _read_xyz(path: Path, data: bytes) -> np.ndarray:
    """X y z per line (spaces, tabs or commas; '#' comments; an optional header line; further
    columns ignored).
    """
    if b'#' in data:
        data = re.sub(rb'(?m)^[ \t]*#[^\n]*$', b'', data)        # lines kept: numbers stay
    text = data.replace(b',', b' ').replace(b'\t', b' ').replace(b'\r', b' ')
    found = re.search(rb'(?m)^ *\S[^\n]*$', text)
    if found is None:
        raise ScanFileError(f'{path}: no points')
    first_line = text.count(b'\n', 0, found.start()) + 1
    words = found.group().split()
    start = found.start()
    if len(words) < 3 or _parse_numbers(b' '.join(words)) is None:
        if [w.lower() for w in words[:3]] != [b'x', b'y', b'z']:
            raise ScanFileError(f'{path}: line {first_line}: header must begin x y z, got '
                                f'{found.group().strip()[:60].decode(errors="replace")!r}')
        start, first_line = found.end() + 1, first_line + 1
        found = re.search(rb'(?m)^ *\S[^\n]*$', text, start)
        if found is None:
            raise ScanFileError(f'{path}: no points')
    ncols = len(found.group().split())
    body = text[start:]
    lines = body.count(b'\n') + 1 - len(re.findall(rb'(?m)^ *$', body))
    a = _parse_numbers(body)
    if a is None or ncols < 3 or a.size != ncols * lines:
        _bad_xyz(path, body, first_line, ncols)
    return _finite(path, np.ascontiguousarray(a.reshape(lines, ncols)[:, :3]))


def _bad_xyz(path: Path, body: bytes, first_line: int, ncols: int) -> None:
    """Raise ScanFileError naming the first line that is not ``ncols`` >= 3 numbers."""
    for k, ln in enumerate(body.split(b'\n'), start=first_line):
        w = ln.split()
        if not w:
            continue
        if len(w) < 3 or _parse_numbers(b' '.join(w)) is None:
            raise ScanFileError(f'{path}: line {k}: expected x y z numbers, got '
                                f'{ln.strip()[:60].decode(errors="replace")!r}')
        if len(w) != ncols:
            raise ScanFileError(f'{path}: line {k}: {len(w)} values, the first line has '
                                f'{ncols}')
    raise ScanFileError(f'{path}: the points could not be read')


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
