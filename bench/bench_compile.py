"""Where numba's compilation of a warm-up group goes: from an empty cache, the group's total,
LLVM's share (per-function passes, the final module's passes, machine code) and the compiled
libraries that take longest (each with its LLVM IR: a library holds its function and, linked
in again, every function it calls).

    source scripts/env.sh && python bench/bench_compile.py [GROUP] [N] [ir|functions]

GROUP: ik (the default), driver, planner or contract.

N: how many libraries to list (default 15). ``ir``: also the IR numba itself hands LLVM for
each library (before linking; its text is made once more, which adds a few seconds) and its
``extractvalue`` count: the arrays of bundles flattened at calls and the references their
holders take and drop (roboturb_description/bundles.py says why). ``functions``: instead of
the libraries, each compiled function's own compile time (numba's ``numba:compile`` events,
less the functions it compiled inside) and its number of signatures: a numba function
compiled for many signatures, or one that should not be there at all (the unicode code
behind an array assigned to a slice), shows here. Nothing is written to the installed
caches. ``ROBOTURB_LINK_ONLY=0`` before the command compiles as numba does by itself, every
inner kernel's library finalized on its own (roboturb_description/link_only.py): the A/B of
that. A linked-only library is never finalized, so it is not among the libraries listed.
"""

import os
import sys
import tempfile
import time


def _function_times():
    """A numba event listener of each compiled function's own compile time: a numba:compile
    event's, less the events nested in it (numba is imported here, after its cache folder is
    set).
    """
    from numba.core import event

    class FunctionTimes(event.Listener):
        def __init__(self) -> None:
            self.stack, self.own, self.count = [], {}, {}

        def on_start(self, ev) -> None:
            f = getattr(ev.data.get('dispatcher'), 'py_func', None)
            name = f'{f.__module__}.{f.__qualname__}' if f is not None else '?'
            self.stack.append([name, time.perf_counter(), 0.0])

        def on_end(self, ev) -> None:
            if not self.stack:
                return
            name, t0, inside = self.stack.pop()
            dt = time.perf_counter() - t0
            self.own[name] = self.own.get(name, 0.0) + dt - inside
            self.count[name] = self.count.get(name, 0) + 1
            if self.stack:
                self.stack[-1][2] += dt

        def print(self, top: int) -> None:
            print(f'  {sum(self.count.values())} signatures of {len(self.count)} functions')
            for name, seconds in sorted(self.own.items(), key=lambda kv: -kv[1])[:top]:
                print(f'  {seconds:6.2f} s  x{self.count[name]:<3d} {name}')

    listener = FunctionTimes()
    event.register('numba:compile', listener)
    return listener


def main(group: str = 'ik', top: int = 15, mode: str = '') -> None:
    os.environ['NUMBA_CACHE_DIR'] = tempfile.mkdtemp(prefix='bench_compile_')
    from numba.core import codegen
    ir = mode == 'ir'
    functions = _function_times() if mode == 'functions' else None

    spent = {'function passes': 0.0, 'final module passes': 0.0, 'machine code': 0.0}
    libraries = []

    def timed(name, method):
        def run(*args):
            t0 = time.perf_counter()
            try:
                return method(*args)
            finally:
                spent[name] += time.perf_counter() - t0
        return run

    cpu, jit = codegen.CPUCodeLibrary, codegen.JITCodeLibrary
    cpu._optimize_functions = timed('function passes', cpu._optimize_functions)
    cpu._optimize_final_module = timed('final module passes', cpu._optimize_final_module)
    jit._finalize_specific = timed('machine code', jit._finalize_specific)
    finalize = cpu.finalize

    def finalize_and_record(self):
        t0 = time.perf_counter()
        finalize(self)
        functions = sum(1 for f in self._final_module.functions if not f.is_declaration)
        libraries.append((time.perf_counter() - t0, self.name, functions,
                          len(str(self._final_module)), id(self)))
    cpu.finalize = finalize_and_record
    own = {}
    if ir:
        add_ir_module = cpu.add_ir_module

        def add_and_record(self, ir_module):
            text = str(ir_module)
            size, extracts = own.get(id(self), (0, 0))
            own[id(self)] = (size + len(text), extracts + text.count(' = extractvalue '))
            return add_ir_module(self, ir_module)
        cpu.add_ir_module = add_and_record

    from roboturb_bringup.warmup import GROUPS
    t0 = time.perf_counter()
    GROUPS[group]()
    total = time.perf_counter() - t0
    llvm = sum(spent.values())
    print(f'{group}: {total:.1f} s from an empty cache, {len(libraries)} libraries, '
          f'{sum(r[3] for r in libraries) / 1e6:.1f} MB of LLVM IR in all')
    print(f'  LLVM {llvm:.1f} s (' + ', '.join(f'{k} {v:.1f}' for k, v in spent.items())
          + f'); numba\'s front end and the rest {total - llvm:.1f} s')
    if functions is not None:
        functions.print(top)
        return
    if ir:
        print(f'  numba\'s own IR {sum(v[0] for v in own.values()) / 1e6:.1f} MB, '
              f'{sum(v[1] for v in own.values())} extractvalue')
    for seconds, name, functions, size, key in sorted(libraries, reverse=True)[:top]:
        mine = (f'  own {own[key][0] / 1e6:5.2f} MB {own[key][1]:6d} extractvalue'
                if key in own else '')
        print(f'  {seconds:6.2f} s  {functions:4d} functions  {size / 1e6:5.2f} MB{mine}  '
              f'{name[:60]}')


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else 'ik', int(sys.argv[2]) if len(sys.argv) > 2 else 15,
         sys.argv[3] if len(sys.argv) > 3 else '')
