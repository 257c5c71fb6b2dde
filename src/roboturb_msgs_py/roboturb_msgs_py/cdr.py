"""Reading serialized ROS 2 messages (a raw subscription's bytes) field by field: sizes can be
checked before anything large is decoded, and arrays come out as numpy views, not Python
objects (the interpreter lock is held for microseconds, not for a whole message). No ROS
imports.

The format is little-endian CDR (XCDR1) as rmw serializes messages: a 4-byte encapsulation
header, then the fields in order, each aligned to its size relative to the body's start.
"""

from __future__ import annotations

import numpy as np

from .errors import ContractError


class CDRReader:
    """Sequential reader of one serialized message; ``what`` names it in errors."""

    def __init__(self, raw: bytes, what: str = 'serialized message') -> None:
        self.what = what
        if len(raw) < 4 or raw[1] not in (0, 1):
            raise ContractError(f'{what}: bad CDR encapsulation header')
        if raw[1] != 1:
            raise ContractError(f'{what}: big-endian CDR is not supported')
        self.buf = memoryview(raw)
        self.pos = 4

    def _align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def _need(self, n: int, field: str) -> None:
        if self.pos + n > len(self.buf):
            raise ContractError(f'{self.what}: {field} truncated at byte {self.pos}')

    def u8(self) -> int:
        self._need(1, 'byte')
        v = self.buf[self.pos]
        self.pos += 1
        return v

    def u32(self) -> int:
        self._align(4)
        self._need(4, 'integer')
        v = int.from_bytes(self.buf[self.pos:self.pos + 4], 'little')
        self.pos += 4
        return v

    def i32(self) -> int:
        v = self.u32()
        return v - (1 << 32) if v >= 1 << 31 else v

    def string(self) -> str:
        n = self.u32()
        self._need(n, 'string')
        s = bytes(self.buf[self.pos:self.pos + n]).rstrip(b'\0').decode('utf-8', 'replace')
        self.pos += n
        return s

    def octets(self) -> memoryview:
        """A sequence<uint8> as a view of the buffer (no copy)."""
        n = self.u32()
        self._need(n, f'byte array of {n} bytes')
        v = self.buf[self.pos:self.pos + n]
        self.pos += n
        return v

    def peek_octets_length(self) -> int:
        """The length of the sequence<uint8> that follows, without reading it."""
        at = self.pos
        n = self.u32()
        self.pos = at
        return n

    def doubles(self) -> tuple[np.ndarray, int, int]:
        """A sequence<double>: (values, offset of its count, offset of its values)."""
        n = self.u32()
        count_at = self.pos - 4
        if n == 0:
            return np.empty(0), count_at, self.pos
        self._align(8)
        self._need(8 * n, f'array of {n} doubles')
        at = self.pos
        v = np.frombuffer(self.buf[at:at + 8 * n], dtype='<f8')
        self.pos = at + 8 * n
        return v, count_at, at
