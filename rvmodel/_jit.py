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
it off by default.  Importing this module turns it on for the process
(``NUMBA_SLP_VECTORIZE=1``, in the environment too, so that numba's config
reloads and subprocesses keep it): the lockstep sweep is then 2x faster; the
one-set kernels were measured 8 % slower with it, and are not used by the
dynamic solver.
"""

from __future__ import annotations

import functools
import os

os.environ["NUMBA_SLP_VECTORIZE"] = "1"

import numba  # noqa: E402  (after the environment is set)
from llvmlite import ir  # noqa: E402
from numba import njit, types  # noqa: E402
from numba.extending import intrinsic  # noqa: E402

numba.config.SLP_VECTORIZE = 1  # numba may have been imported before this module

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
