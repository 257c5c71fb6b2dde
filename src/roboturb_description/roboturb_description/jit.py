"""How the project's kernels are compiled (numba): two decorators, one per kind of caller.

* :func:`kernel`: a compiled function Python calls (and compiled code may call too).
* :func:`inner`: a compiled function only compiled code calls. numba builds no CPython wrapper
  for it (the code that unboxes every argument from Python objects: for a function that takes
  named tuples of fifty arrays, four times its own code), so its compilation is shorter.
  Calling it from Python crashes the interpreter: the workspace test
  ``test_inner_kernels_are_not_called_from_python`` finds every such call in the tree.

Both are cached beside their module (``cache=True``) and build no C-callback wrapper (no kernel
is passed as a function pointer). The small helpers that are inlined (``inline='always'``) keep
plain ``njit``: they are compiled on their own only when Python calls them.

Importing this module makes the code of every kernel with no CPython wrapper linked only into
its callers (:mod:`roboturb_description.link_only`): an inner kernel is optimized and emitted
as machine code once, inside the root kernel Python calls, not once more at every level.
"""

from __future__ import annotations

from numba import njit

from .link_only import install

install()

_OPTIONS = {'cache': True, 'no_cfunc_wrapper': True}


def kernel(fn=None, **options):
    """``njit`` for a function Python calls: cached, no C-callback wrapper; ``options`` as
    njit's (``nogil=True``, ...). Used bare (``@kernel``) or with options.
    """
    if fn is None:
        return lambda f: kernel(f, **options)
    return njit(**_OPTIONS, **options)(fn)


def inner(fn=None, **options):
    """``njit`` for a function only compiled code calls: :func:`kernel`'s options and no CPython
    wrapper.
    """
    if fn is None:
        return lambda f: inner(f, **options)
    return njit(**_OPTIONS, no_cpython_wrapper=True, **options)(fn)
