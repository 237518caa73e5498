"""How the compiled kernels are compiled, in one place.

``kernel`` is ``numba.njit`` with the on-disk cache and numpy's error model:
a float division by zero gives inf or nan (which the Newton loop's finiteness
checks catch) instead of a Python ZeroDivisionError.  The Python error model
puts a branch before every division, and that branch stops LLVM from
vectorising the loops over the pins.

``FAST`` are the fast-math flags of the assembly loops: reassociation (so that
sums over pins vectorise) and fused multiply-add; NaN and infinity keep their
IEEE meaning.

``float_bits`` and ``bits_float`` reinterpret a float64 as an int64 and back
(a free bit cast), for the initial guess of :func:`rvmodel.assembly.inverse_root18`.
"""

from __future__ import annotations

import functools

from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["kernel", "FAST", "float_bits", "bits_float"]

kernel = functools.partial(njit, cache=True, error_model="numpy")
FAST = {"reassoc", "contract", "arcp", "nsz"}


@intrinsic
def float_bits(typingctx, x):
    """The IEEE-754 bits of a float64, as an int64."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.int64(types.float64), codegen


@intrinsic
def bits_float(typingctx, i):
    """The float64 whose IEEE-754 bits are the int64 ``i``."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.int64), codegen
