"""The executables' entry points: a Ctrl-C while a node's modules load ends it quietly.

An executable imports rclpy, numpy, numba and its kernels for about a second before
``rclpy.init`` takes SIGINT over; Python's own handler would print a ``KeyboardInterrupt``
traceback from inside an import then (or pybind11's "initialization failed" from rclpy's C
extension). Nothing exists yet to clean up, so the process ends at once with exit code 0, as a
Ctrl-C of a running node does. Standard library only: this module is the first a script loads.
"""

import importlib
import os
import signal
from typing import Any, Callable


def _end_quietly(signum: int, frame: Any) -> None:
    os._exit(0)


def quiet_entry(module: str, function: str = 'main') -> Callable[[], Any]:
    """A console script's entry point: import ``module`` with SIGINT ending the process
    silently, then restore Python's handler and return ``module.function()``.
    """
    def entry() -> Any:
        # a process started with SIGINT ignored (a shell's background job) keeps ignoring it
        quiet = signal.getsignal(signal.SIGINT) is signal.default_int_handler
        if quiet:
            signal.signal(signal.SIGINT, _end_quietly)
        try:
            target = getattr(importlib.import_module(module), function)
        finally:
            if quiet:
                signal.signal(signal.SIGINT, signal.default_int_handler)
        return target()
    entry.__doc__ = f'The executable of {module}.{function}, quiet on Ctrl-C while it loads.'
    entry.target = f'{module}:{function}'
    return entry
