"""The code of a kernel only compiled code calls is linked into its callers, never emitted alone.

numba gives every compiled function a library of its own and finalizes it at once: it links in
its callees, runs LLVM's module passes over the whole and emits machine code for it. A caller
then links that library in and does the same once more, so a kernel ``k`` levels below a root
is optimized and emitted ``k + 1`` times. For a kernel with no CPython wrapper (an
:func:`roboturb_description.jit.inner` kernel, numba's own overloads) only the root's copy is
ever run: numba gives it no entry point Python could call (its address is 0), its callers link
its LLVM module, not its machine code, and its cache is never what a caller loads. Here such a
library is *linked only*: its callees are linked in and its module is kept for its callers,
with no module passes and no machine code of its own; the root that links it optimizes and
emits everything once. Measured from an empty cache, the IK's kernels 61-62 -> 44-50 s and the
driver's 53 -> 40 s, the roots' speed unchanged (bench/README.md).

It changes how numba treats those libraries, not what they compute: the root's passes see the
callees' IR before their own module passes rather than after, and with no fast-math anywhere
the code computes the same to the bit (test_link_only.py). An inner kernel's cache entry is
its linked module as LLVM bitcode (numba's own ``'bitcode'`` form), which a later process links
into a root it compiles. It replaces three of numba's internals (``CPUContext.get_executable``,
``CPUCodeLibrary.finalize`` and ``serialize_using_object_code``, each going numba's own way for
any other library), and only on the numba release they were read from (:data:`NUMBA_RELEASE`);
under another numba is left as it is (slower to compile, the same results).
``ROBOTURB_LINK_ONLY=0`` in the environment turns it off (for comparisons).
:mod:`roboturb_description.jit` calls :func:`install`.
"""

from __future__ import annotations

import functools
import os

NUMBA_RELEASE = '0.68.'     # the numba whose internals this reads (requirements.txt pins it)


@functools.cache
def install() -> bool:
    """Make the libraries of kernels without a CPython wrapper linked only, once per process;
    whether this process links them only.
    """
    if os.environ.get('ROBOTURB_LINK_ONLY', '1') == '0':
        return False
    import numba
    if not numba.__version__.startswith(NUMBA_RELEASE):
        return False
    from numba import _dynfunc
    from numba.core import cpu
    from numba.core.codegen import CPUCodeLibrary
    get_executable = cpu.CPUContext.get_executable
    finalize = CPUCodeLibrary.finalize
    serialize = CPUCodeLibrary.serialize_using_object_code

    def executable(self, library, fndesc, env):
        # called once a function is lowered, before anything is finalized; a library loaded
        # from a cache is finalized already and goes the usual way
        if not library._finalized and not _defines(library, fndesc.llvm_cpython_wrapper_name):
            library._roboturb_link_only = True
            # numba's entry point for a function with no wrapper: address 0 (never called).
            # Its environment is left unset, as numba leaves the copy a root links in
            return _dynfunc.make_function(fndesc.lookup_module(),
                                          fndesc.qualname.split('.')[-1],
                                          f'linked-only code of {fndesc.qualname!r}', 0, env,
                                          (library,))
        return get_executable(self, library, fndesc, env)

    def finalize_linked_only(self):
        if not getattr(self, '_roboturb_link_only', False):
            return finalize(self)
        seen = set()
        for callee in self._linking_libraries:
            if callee not in seen:
                seen.add(callee)
                self._reload_init.update(callee._reload_init)
                self._final_module.link_in(callee._get_module_for_linking(), preserve=True)
        self._finalized = True

    def serialize_linked_only(self):
        if not getattr(self, '_roboturb_link_only', False):
            return serialize(self)
        self._ensure_finalized()
        return (self.name, 'bitcode', self._final_module.as_bitcode())

    cpu.CPUContext.get_executable = executable
    CPUCodeLibrary.finalize = finalize_linked_only
    CPUCodeLibrary.serialize_using_object_code = serialize_linked_only
    return True


def _defines(library, name: str) -> bool:
    try:
        return not library._final_module.get_function(name).is_declaration
    except NameError:
        return False
