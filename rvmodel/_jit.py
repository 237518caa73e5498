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

SLP vectorisation.  The lockstep kernels (:mod:`rvmodel.lanes`) work on vectors
of one value per error set, written as short loops that LLVM unrolls; only its
SLP ("superword") vectoriser packs those into SIMD registers, and numba leaves
it off.  :func:`slp_vectorization` turns it on for what is compiled inside it:
the dynamic solver's lockstep sweep (2x faster with it).  The one-set kernels
are compiled without it (it made the quasi-static solver 8-11 % slower): the
warm-up (:mod:`rvmodel._warmup`) compiles them first, outside.
"""

from __future__ import annotations

import contextlib
import functools

import numba
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["kernel", "FAST", "float_bits", "bits_float", "slp_vectorization"]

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


@contextlib.contextmanager
def slp_vectorization():
    """Kernels compiled inside this context get LLVM's SLP vectoriser (a kernel compiled
    before, or loaded from the cache, is as it was)."""
    before = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = before
