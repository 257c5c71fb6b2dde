"""Budgets of long work: time and memory allowed, derived from the input, checked as the work
goes, and cooperative cancellation (a newer request, a node shutting down). No ROS imports.

Work calls :meth:`Budget.check` at its natural steps (a stage, a layer, a chunk of boxes); the
check raises :class:`Stopped` with the reason, so the work ends at the next step with nothing
partial left behind.
"""

from __future__ import annotations

import math
import os
import time
from typing import Callable, Optional

from . import pools

_PAGE = os.sysconf('SC_PAGE_SIZE') if hasattr(os, 'sysconf') else 4096


class Stopped(RuntimeError):
    """Work ended before its result: ``cancelled`` (superseded or shutting down) or out of
    budget (the message says which budget and where).
    """

    def __init__(self, message: str, cancelled: bool = False) -> None:
        super().__init__(message)
        self.cancelled = cancelled


def resident_bytes() -> int:
    """This process's resident memory, bytes (Linux /proc; 0 where unknown)."""
    try:
        with open('/proc/self/statm', 'rb') as f:
            return int(f.read().split()[1]) * _PAGE
    except (OSError, ValueError, IndexError):
        return 0


class Budget:
    """``seconds`` of wall-clock work and ``memory_bytes`` of growth of the resident memory
    from the budget's creation; ``cancelled()`` true (or the node's pools stopping) cancels.
    ``what`` names the work in the messages ("plan of a 31 x 61 grid").
    """

    def __init__(self, what: str, seconds: float = math.inf, memory_bytes: float = math.inf,
                 cancelled: Optional[Callable[[], bool]] = None) -> None:
        self.what, self.seconds, self.memory_bytes = what, seconds, memory_bytes
        self._cancelled = cancelled or (lambda: False)
        self.started = time.monotonic()
        self.resident_at_start = resident_bytes()

    def elapsed(self) -> float:
        return time.monotonic() - self.started

    def check(self, where: str) -> None:
        """Raise Stopped if the work is cancelled or over its budget (``where``: the step)."""
        if self._cancelled() or pools.stopping():
            raise Stopped(f'{self.what} cancelled at {where}', cancelled=True)
        spent = self.elapsed()
        if spent > self.seconds:
            raise Stopped(f'{self.what} stopped at {where}: {spent:.1f} s used, above its '
                          f'budget of {self.seconds:.0f} s')
        if self.memory_bytes < math.inf:
            grown = resident_bytes() - self.resident_at_start
            if grown > self.memory_bytes:
                raise Stopped(f'{self.what} stopped at {where}: memory grew by '
                              f'{grown / 2 ** 20:.0f} MiB, above its budget of '
                              f'{self.memory_bytes / 2 ** 20:.0f} MiB')


UNLIMITED = Budget('work')
