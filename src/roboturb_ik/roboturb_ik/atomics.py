"""Acquire loads and release stores of int64 array elements in compiled code (numba).

Two compiled loops on two threads (a run and the thread that follows it) hand points over by
counters: a plain load in a loop may be hoisted out of it and plain stores reordered by the
compiler; these are LLVM's atomic accesses, so a value stored with release is seen with every
write before it by a thread that loads it with acquire (on x86 both are plain moves).
"""

from __future__ import annotations

import platform

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


def _element_pointer(context, builder, sig, args):
    arr_t = sig.args[0]
    arr = context.make_array(arr_t)(context, builder, value=args[0])
    return cgutils.get_item_pointer(context, builder, arr_t, arr, [args[1]],
                                    wraparound=False)


def _check(arr, index) -> None:
    if not (isinstance(arr, types.Array) and arr.dtype == types.int64 and arr.ndim == 1
            and isinstance(index, types.Integer)):
        raise TypeError(f'need an int64 vector and an integer index, got {arr}, {index}')


@intrinsic
def _load_acquire(typingctx, arr, index):
    _check(arr, index)

    def codegen(context, builder, sig, args):
        return builder.load_atomic(_element_pointer(context, builder, sig, args), 'acquire', 8)
    return types.int64(arr, index), codegen


@intrinsic
def _store_release(typingctx, arr, index, value):
    _check(arr, index)

    def codegen(context, builder, sig, args):
        v = context.cast(builder, args[2], sig.args[2], types.int64)
        builder.store_atomic(v, _element_pointer(context, builder, sig, args), 'release', 8)
        return context.get_dummy_value()
    return types.void(arr, index, value), codegen


@njit(cache=True, inline='always')
def load_acquire(arr, index):
    """arr[index] (int64), seeing every write made before the release store of it."""
    return _load_acquire(arr, index)


@njit(cache=True, inline='always')
def store_release(arr, index, value):
    """arr[index] = value (int64), after every write before it (for an acquire load)."""
    _store_release(arr, index, value)



@intrinsic
def _compare_exchange(typingctx, arr, index, expected, value):
    _check(arr, index)

    def codegen(context, builder, sig, args):
        exp = context.cast(builder, args[2], sig.args[2], types.int64)
        val = context.cast(builder, args[3], sig.args[3], types.int64)
        out = builder.cmpxchg(_element_pointer(context, builder, sig, args), exp, val,
                              'acq_rel', 'acquire')
        return builder.extract_value(out, 1)
    return types.boolean(arr, index, expected, value), codegen


@njit(cache=True, inline='always')
def compare_exchange(arr, index, expected, value):
    """arr[index] = value if it is ``expected`` (int64, atomically; acquire and release);
    whether it was.
    """
    return _compare_exchange(arr, index, expected, value)


_MACHINE = platform.machine().lower()


@intrinsic
def _spin_pause(typingctx):
    def codegen(context, builder, sig, args):
        # x86's PAUSE (and aarch64's YIELD): a waiting loop leaves the core's resources to
        # the other thread on it, and leaves the memory order alone
        if _MACHINE in ('x86_64', 'amd64', 'i686', 'x86'):
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), []),
                                                'llvm.x86.sse2.pause')
            builder.call(fn, [])
        elif _MACHINE in ('aarch64', 'arm64'):
            fn = cgutils.get_or_insert_function(
                builder.module, ir.FunctionType(ir.VoidType(), [ir.IntType(32)]),
                'llvm.aarch64.hint')
            builder.call(fn, [ir.Constant(ir.IntType(32), 1)])
        return context.get_dummy_value()
    return types.void(), codegen


@njit(cache=True, inline='always')
def spin_pause():
    """A hint to the core, in a loop that waits for another thread's store."""
    _spin_pause()
