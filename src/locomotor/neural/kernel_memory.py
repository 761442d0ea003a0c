"""Raw memory views for the numba kernels: one int64 pointer table instead of many arrays.

This is the low-level memory layer under the compiled models (the synaptic filters of
:mod:`locomotor.neural.synapse_kernels`, the Izhikevich network step of
:mod:`locomotor.neural.izhikevich`); nothing here knows a model.

numba's dispatcher types every array argument on every call (~50-100 ns each), so a kernel
with a dozen arrays spends more time being called than a small network spends stepping. The
kernels therefore take one int64 *pointer table* per object (the data address of each of its
arrays, plus sizes, from :func:`address_of`) and rebuild the arrays inside with the views
below (``numba.carray`` over :func:`as_pointer`). The object owning a table keeps references
to the arrays it points into (its own frozen fields), so they stay alive and in place as long
as the table does; tables are rebuilt, never copied, by copy and pickle (see the owners'
``__reduce__`` methods).

The compiled helpers are inlined into the kernels that call them. numba's on-disk cache is
keyed on the file of the cached kernel only, so after editing a helper here touch
``synapses.py`` and ``izhikevich.py`` (or delete their cached ``*.nbi`` / ``*.nbc`` files in
``__pycache__``) before measuring or testing.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = [
    "address_of",
    "as_pointer",
    "bool_at",
    "f64_2d_at",
    "f64_at",
    "i64_at",
    "prefetch_line",
    "trailing_zeros",
    "u32_at",
    "u64_at",
]


@intrinsic
def as_pointer(typingctx, address):  # pragma: no cover - compiled
    """Reinterpret an int64 data address as a ``void*`` for ``numba.carray``."""
    signature = types.voidptr(address)

    def codegen(context, builder, signature, arguments):
        return builder.inttoptr(arguments[0], cgutils.voidptr_t)

    return signature, codegen


@numba.njit(cache=True, inline="always")
def f64_at(address, size):  # pragma: no cover - compiled
    """float64 array of ``size`` items at ``address``."""
    return numba.carray(as_pointer(address), (size,), dtype=np.float64)


@numba.njit(cache=True, inline="always")
def i64_at(address, size):  # pragma: no cover - compiled
    """int64 array of ``size`` items at ``address``."""
    return numba.carray(as_pointer(address), (size,), dtype=np.int64)


@numba.njit(cache=True, inline="always")
def u32_at(address, size):  # pragma: no cover - compiled
    """uint32 array of ``size`` items at ``address``."""
    return numba.carray(as_pointer(address), (size,), dtype=np.uint32)


@numba.njit(cache=True, inline="always")
def f64_2d_at(address, rows, cols):  # pragma: no cover - compiled
    """(rows, cols) C-ordered float64 array at ``address``."""
    return numba.carray(as_pointer(address), (rows, cols), dtype=np.float64)


@intrinsic
def prefetch_line(typingctx, address):  # pragma: no cover - compiled
    """Hint the cache line at ``address`` into the cache (``llvm.prefetch``; no fault)."""
    signature = types.void(address)

    def codegen(context, builder, signature, arguments):
        pointer = builder.inttoptr(arguments[0], cgutils.voidptr_t)
        int32 = ir.IntType(32)
        function = builder.module.declare_intrinsic(
            "llvm.prefetch",
            [cgutils.voidptr_t],
            ir.FunctionType(ir.VoidType(), [cgutils.voidptr_t, int32, int32, int32]),
        )
        # Read access, high temporal locality, data cache.
        builder.call(function, [pointer, int32(0), int32(3), int32(1)])
        return context.get_dummy_value()

    return signature, codegen


@intrinsic
def trailing_zeros(typingctx, word):  # pragma: no cover - compiled
    """Number of trailing zero bits of a uint64 (``llvm.cttz``; 64 for 0)."""
    signature = types.uint64(types.uint64)

    def codegen(context, builder, signature, arguments):
        # (value, is_zero_poison = false): llvmlite builds the i64 (i64, i1) signature.
        function = builder.module.declare_intrinsic("llvm.cttz", [ir.IntType(64), ir.IntType(1)])
        return builder.call(function, [arguments[0], ir.IntType(1)(0)])

    return signature, codegen


@numba.njit(cache=True, inline="always")
def bool_at(address, size):  # pragma: no cover - compiled
    """Boolean array of ``size`` items at ``address``."""
    return numba.carray(as_pointer(address), (size,), dtype=np.bool_)


@numba.njit(cache=True, inline="always")
def u64_at(address, size):  # pragma: no cover - compiled
    """uint64 array of ``size`` items at ``address`` (8 bools at a time)."""
    return numba.carray(as_pointer(address), (size,), dtype=np.uint64)


def address_of(array: np.ndarray) -> int:
    """Data address of a C-contiguous array, for a pointer table."""
    return int(array.ctypes.data)

