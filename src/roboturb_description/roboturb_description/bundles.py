"""Bundles of arrays the compiled kernels pass by reference (numba structrefs): the base type
every bundle's numba type derives from (:class:`Fields`) and :func:`made`, a bundle Python
also reads.

A named tuple of arrays is flattened by numba into machine words (7 for a 1-d array, 11 for a
3-d one) at every compiled call that passes it, and every compiled function that holds it
takes and drops a reference to each of its arrays at each of its exits: numba's front end and
LLVM both grow with the bundles, at every level of the calls. A structref is one reference; a
field reads as a named tuple's (``net.T_base``) and costs a few nanoseconds (two atomic
operations). A bundle is made by a cached compiled constructor of its module: the proxy's own
constructor, called from Python, is compiled again in every process, as are its attribute
getters (bench/README.md gives the figures).
"""

from __future__ import annotations

import numpy as np
from numba import types
from numba.experimental import structref


class Fields(types.StructRef):
    """The numba type of a bundle: its fields' types without literal values (a bundle made
    with the integer 2 and one made with 3 are one type, compiled once).
    """

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


def made(ctor, fields, arrays, dtypes) -> structref.StructRefProxy:
    """The proxy ``ctor`` (a compiled constructor) makes of ``arrays`` (C-contiguous, of
    ``dtypes``; a dtype None passes its value as it is), with those arrays also as Python
    attributes (``proxy.T_base``): numba's own attribute of a proxy compiles a getter in every
    process; these are the same arrays, which the kernels change in place.
    """
    arrays = tuple(a if t is None else np.ascontiguousarray(a, dtype=t)
                   for a, t in zip(arrays, dtypes))
    proxy = ctor(*arrays)
    for name, array in zip(fields, arrays):
        setattr(proxy, name, array)
    return proxy
