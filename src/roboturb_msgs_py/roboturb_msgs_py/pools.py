"""Worker thread pools that algorithm modules start on first use, ended together at a node's
shutdown (ROS-free).

A module-level ThreadPoolExecutor's idle threads are not daemons: left running after a node
spins down, they keep its process alive (run_node then ended it after its 3 s deadline). Each
pool here registers itself; :func:`shutdown_all` (run_node calls it) ends every one, and the
next use starts it again.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

_REGISTRY: list['LazyPool'] = []
_LOCK = threading.Lock()


class LazyPool:
    """A ThreadPoolExecutor of ``workers`` threads named ``name``, created on first use."""

    def __init__(self, workers: int, name: str) -> None:
        self.workers, self.name = workers, name
        self._pool: ThreadPoolExecutor | None = None
        with _LOCK:
            _REGISTRY.append(self)

    def get(self) -> ThreadPoolExecutor:
        with _LOCK:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix=self.name)
            return self._pool

    def shutdown(self) -> None:
        """End the threads once the work in hand is done."""
        with _LOCK:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True)


def shutdown_all() -> None:
    """End every registered pool's threads (a node's shutdown)."""
    for pool in list(_REGISTRY):
        pool.shutdown()
