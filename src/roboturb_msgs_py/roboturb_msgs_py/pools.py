"""Worker thread pools that algorithm modules start on first use, ended together at a node's
shutdown (ROS-free).

A module-level ThreadPoolExecutor's idle threads are not daemons: left running after a node
spins down, they keep its process alive. Each pool here registers itself; :func:`shutdown_all`
(run_node calls it) asks the running work to stop (:func:`stopping`, which budgets check), drops
the queued work and lets the threads end without waiting for them; the next use starts a pool
again.
"""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

_REGISTRY: list['LazyPool'] = []
_LOCK = threading.Lock()
_STOPPING = threading.Event()


def stopping() -> bool:
    """True once shutdown_all was called, until a pool is used again."""
    return _STOPPING.is_set()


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
                _STOPPING.clear()
                self._pool = ThreadPoolExecutor(self.workers, thread_name_prefix=self.name)
            return self._pool

    def shutdown(self, wait: bool = True) -> None:
        """End the threads: queued work is dropped; ``wait`` for the work in hand."""
        with _LOCK:
            pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=wait, cancel_futures=True)


def shutdown_all(wait: bool = True) -> None:
    """Ask the running work to stop and end every registered pool's threads (a node's
    shutdown; run_node does not ``wait``: a thread in a compiled kernel finishes its chunk).
    """
    _STOPPING.set()
    for pool in list(_REGISTRY):
        pool.shutdown(wait)
