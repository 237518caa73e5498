"""How the compiled kernels are compiled, in one place.

``kernel`` is ``numba.njit`` with the on-disk cache and numpy's error model:
a float division by zero gives inf or nan (which the Newton loop's finiteness
checks catch) instead of a Python ZeroDivisionError.  The Python error model
puts a branch before every division, and that branch stops LLVM from
vectorising the loops over the pins.

``FAST`` are the fast-math flags of the assembly loops: reassociation (so that
sums over pins vectorise) and fused multiply-add; NaN and infinity keep their
IEEE meaning.

``high_word`` and ``from_high_word`` read the upper 32 bits of a float64 (sign,
exponent and the top 20 bits of the mantissa) as an int32, and make a float64 of
an int32 upper word with a zero lower word: bit operations, for the initial guess
of :func:`rvmodel.reducer.laws.inverse_root18`.  Only 32-bit integers take part, because
only they convert to and from float64 on SIMD lanes without AVX-512: with 64-bit
words (a conversion of the whole bit pattern) the pin loop left its SIMD lanes for
four scalar conversions each way per vector of pins on an AVX2 machine.

``unsigned_index`` makes an array index unsigned.  numba tests a signed index
for a negative value (to count it from the end); where the index is not the loop
counter itself (the pins of disc j are columns 40 j + k), LLVM cannot see through
that test, and a loop over the pins is either not vectorised at all (the
geometry's loops were scalar code) or loads its arrays element by element (the pin
contacts' loop over a window).  An unsigned index has no such test.

SLP vectorisation.  The lockstep kernels (:mod:`rvmodel.numerics.lanes`) work on vectors
of one value per error set, written as short loops that LLVM unrolls; only its
SLP ("superword") vectoriser packs those into SIMD registers, and numba leaves
it off.  :func:`slp_vectorization` turns it on for what is compiled inside it:
the dynamic solver's lockstep sweep (2x faster with it).  The one-set kernels
are compiled without it (it made the quasi-static solver 8-11 % slower): the
warm-up (:mod:`rvmodel.numerics.warmup`) compiles them first, outside.

Loop interleaving.  LLVM's loop vectoriser runs several vectors of a loop per
iteration (independent chains in flight) only in loops whose cost is below
``-small-loop-cost`` (20).  The pins' loops are far above it, and ran one vector
of 4 pins at a time: the roots' loop one chain of some thirty dependent
operations.  Inside :func:`slp_vectorization` the limit is 500: LLVM then runs
the roots' loop four vectors at a time and leaves the force loops at one.  What
a window leaves over, up to 12 pins, gets a vector loop of its own
(``-epilogue-vectorization-force-VF=4``), not scalar iterations.  A stand-alone
pin window (24 or 28 pins): 0.89-0.91x the time without the tangent,
0.96-0.97x with it; the dynamic batch 0.95-0.96x on the tight Monte Carlo sets
and 0.97x on the cam case, with bit-identical results (A/B, docs/model.md).
Forcing two vectors in every loop (``-force-vector-interleave=2``) slowed the
tangent's loop and windows of 28 pins: 0.97-0.99x.  These are process-wide
LLVM options: set on entry, LLVM's defaults restored on exit.

Compile time.  numba compiles a kernel called with a constant True or False for that
constant, yet it types and lowers both branches of an ``if`` on it (only LLVM drops the
dead one); a branch on a constant that an inlined body receives is dropped by numba itself.
So the flags are constants only where they pay in the hot loops (``damping`` and the
tangent in the pin loops, the lockstep's tangent), with one call per case that is needed
(not one per combination of flags), and :func:`run_time` flags elsewhere.  Inlining
(``inline="always"``) copies the callee's IR block by block, each block with the callee's
whole table of variables, a cost of blocks times variables; but a call of a kernel of its
own passes the bundles' 200-odd scalars, and the element kernels stay inlined (called,
they made a one-set residual 10 % slower and the lockstep sweep 5-13 %).  A kernel's LLVM
module holds the code of every kernel it calls, optimised again at each level.

One body for one error set and for LANES sets in lockstep.  The element kernels,
the factorisation and the solves are written once, over lane vectors: ``load(x,
index)`` reads the value(s) at ``index`` as a tuple of the lanes, ``put(x, index,
l, value)`` stores lane l, and ``lane_width(x, base)`` is the number of lanes,
all three decided by the array's type when numba compiles the body.  In the
one-set layout (x has ``base`` axes, and ``index`` names an entry) there is one
lane, the tuple holds x[index], and the loops over the lanes run once: after
inlining, the code is that of a body written for one set, scalars in registers.
In the lockstep layout (one axis more, the lanes last) there are LANES lanes,
loaded whole before anything is stored (as :func:`lanes_of` does).  None of the
three checks an index or counts a negative one from the end.
"""

from __future__ import annotations

import contextlib
import functools

import numba
import numpy as np
import llvmlite.binding as llvm
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.core.errors import RequireLiteralValue, TypingError
from numba.extending import intrinsic
from numba.np.arrayobj import load_item, make_array, store_item
from numba.np.unsafe.ndarray import to_fixed_tuple

__all__ = ["kernel", "FAST", "high_word", "from_high_word", "unsigned_index", "run_time", "slp_vectorization", "LANES",
           "lanes_of", "load", "put", "lane_width", "filled", "columns"]

kernel = functools.partial(njit, cache=True, error_model="numpy")
FAST = {"reassoc", "contract", "arcp", "nsz"}


@intrinsic
def high_word(typingctx, x):
    """The upper 32 bits of a float64's IEEE-754 bits, as an int32."""
    def codegen(context, builder, signature, args):
        bits = builder.bitcast(args[0], ir.IntType(64))
        return builder.trunc(builder.lshr(bits, ir.Constant(ir.IntType(64), 32)), ir.IntType(32))
    return types.int32(types.float64), codegen


@intrinsic
def from_high_word(typingctx, word):
    """The float64 whose upper 32 IEEE-754 bits are the int32 ``word`` and whose lower 32 are zero."""
    def codegen(context, builder, signature, args):
        bits = builder.shl(builder.zext(args[0], ir.IntType(64)), ir.Constant(ir.IntType(64), 32))
        return builder.bitcast(bits, ir.DoubleType())
    return types.float64(types.int32), codegen


@kernel(inline="always")
def unsigned_index(k):
    """k (>= 0) as an unsigned array index, which numba does not test for a negative value."""
    return np.uint64(k)


@intrinsic
def run_time(typingctx, flag):
    """``flag`` (True or False) as a bool known only at run time.  numba compiles a kernel
    called with a constant True or False once for each constant, without the other's
    branches (what the kernels' ``damping`` is passed so for); a kernel called with
    ``run_time(True)`` is compiled for a bool, and its one variant serves the calls that pass
    a bool variable too.  For flags whose branches lie outside the hot loops."""
    if not isinstance(types.unliteral(flag), types.Boolean):
        raise TypingError(f"run_time: expected a bool, got {flag}")

    def codegen(context, builder, signature, args):
        return context.cast(builder, args[0], signature.args[0], types.boolean)
    return types.boolean(flag), codegen


#: Error sets per lockstep batch (:mod:`rvmodel.numerics.lanes`): 8 doubles, one AVX-512 register or two AVX2 ones.
LANES = 8


@kernel(inline="always")
def lanes_of(x):
    """The LANES values of a lane vector (a 1-d view) as a tuple: loaded together, before
    anything is stored, so that LLVM's SLP vectoriser can pack them into SIMD registers
    (it cannot prove that a store to one array leaves another unchanged, and so would
    keep loads that follow a store in their scalar order)."""
    return to_fixed_tuple(x, LANES)


def _index_count(index) -> int:
    return len(index) if isinstance(index, types.BaseTuple) else 1


def _width(x, axes: int, what: str) -> int:
    """The lanes of array type x indexed by ``axes`` indices: 1 (an entry), LANES (a lane vector)."""
    if not isinstance(x, types.Array) or x.ndim not in (axes, axes + 1):
        raise TypingError(f"{what}: expected an array of {axes} or {axes + 1} axes, got {x}")
    return 1 if x.ndim == axes else LANES


def _pointer(context, builder, x_type, x, index_type, index, lane):
    """The address of x[index] (one lane) or x[index + (lane,)] (lanes last)."""
    if isinstance(index_type, types.BaseTuple):
        parts = [context.cast(builder, builder.extract_value(index, i), index_type[i], types.intp)
                 for i in range(len(index_type))]
    else:
        parts = [context.cast(builder, index, index_type, types.intp)]
    if x_type.ndim > len(parts):
        parts.append(lane)
    return cgutils.get_item_pointer(context, builder, x_type, make_array(x_type)(context, builder, x), parts,
                                    wraparound=False)


@intrinsic
def load(typingctx, x, index):
    """The lanes of x at ``index`` (an integer or a tuple of them) as a tuple: (x[index],)
    where index names an entry of x, (x[index + (0,)], ..., x[index + (LANES - 1,)]) where
    it names a lane vector (x has one axis more)."""
    width = _width(x, _index_count(index), "load")
    tuple_type = types.UniTuple(x.dtype, width)

    def codegen(context, builder, signature, args):
        out = context.get_constant_undef(tuple_type)
        for l in range(width):
            pointer = _pointer(context, builder, signature.args[0], args[0], signature.args[1], args[1],
                               context.get_constant(types.intp, l))
            out = builder.insert_value(out, load_item(context, builder, signature.args[0], pointer), l)
        return out
    return tuple_type(x, index), codegen


@intrinsic
def put(typingctx, x, index, lane, value):
    """Store ``value`` in lane ``lane`` of x at ``index``: x[index] (an entry: the one lane,
    ``lane`` is 0) or x[index + (lane,)] (a lane vector)."""
    _width(x, _index_count(index), "put")

    def codegen(context, builder, signature, args):
        x_type, index_type, lane_type, value_type = signature.args
        pointer = _pointer(context, builder, x_type, args[0], index_type, args[1],
                           context.cast(builder, args[2], lane_type, types.intp))
        store_item(context, builder, x_type, context.cast(builder, args[3], value_type, x_type.dtype), pointer)
        return context.get_dummy_value()
    return types.none(x, index, lane, value), codegen


@intrinsic
def lane_width(typingctx, x, axes):
    """The number of lanes of x, whose entries take ``axes`` indices (a constant): 1 if x
    has ``axes`` axes (one error set), LANES if it has one more (the lanes last)."""
    if not isinstance(axes, types.IntegerLiteral):
        raise RequireLiteralValue("lane_width: the number of axes must be a constant")
    width = _width(x, axes.literal_value, "lane_width")

    def codegen(context, builder, signature, args):
        return context.get_constant(types.intp, width)
    return types.intp(x, axes), codegen


@intrinsic
def filled(typingctx, x, axes, value):
    """A tuple of ``lane_width(x, axes)`` copies of ``value``."""
    if not isinstance(axes, types.IntegerLiteral):
        raise RequireLiteralValue("filled: the number of axes must be a constant")
    width = _width(x, axes.literal_value, "filled")
    value_type = types.unliteral(value)
    tuple_type = types.UniTuple(value_type, width)

    def codegen(context, builder, signature, args):
        item = context.cast(builder, args[2], signature.args[2], value_type)
        out = context.get_constant_undef(tuple_type)
        for l in range(width):
            out = builder.insert_value(out, item, l)
        return out
    return tuple_type(x, axes, value), codegen


@intrinsic
def columns(typingctx, x, row, start, like):
    """The tuple (x[row, start], ..., x[row, start + w - 1]), w the length of the tuple
    ``like``: an element's lanes in a work array whose columns run over (element, lane)."""
    if not (isinstance(x, types.Array) and x.ndim == 2 and isinstance(like, types.UniTuple)):
        raise TypingError(f"columns: expected a 2-d array and a tuple, got {x}, {like}")
    width = like.count
    tuple_type = types.UniTuple(x.dtype, width)

    def codegen(context, builder, signature, args):
        x_type = signature.args[0]
        array = make_array(x_type)(context, builder, args[0])
        r = context.cast(builder, args[1], signature.args[1], types.intp)
        c = context.cast(builder, args[2], signature.args[2], types.intp)
        out = context.get_constant_undef(tuple_type)
        for l in range(width):
            column = builder.add(c, context.get_constant(types.intp, l))
            pointer = cgutils.get_item_pointer(context, builder, x_type, array, [r, column], wraparound=False)
            out = builder.insert_value(out, load_item(context, builder, x_type, pointer), l)
        return out
    return tuple_type(x, row, start, like), codegen


# the loop vectoriser's options inside slp_vectorization (see the module docstring), and
# LLVM's defaults, restored after
_LOOP_OPTIONS = ("-small-loop-cost=500", "-epilogue-vectorization-force-VF=4")
_LOOP_DEFAULTS = ("-small-loop-cost=20", "-epilogue-vectorization-force-VF=1")


@contextlib.contextmanager
def slp_vectorization():
    """Kernels compiled inside this context get LLVM's SLP vectoriser, and its loop
    vectoriser interleaves the pins' loops (a kernel compiled before, or loaded from the
    cache, is as it was)."""
    before = numba.config.SLP_VECTORIZE
    numba.config.SLP_VECTORIZE = 1
    for option in _LOOP_OPTIONS:
        llvm.set_option("", option)
    try:
        yield
    finally:
        numba.config.SLP_VECTORIZE = before
        for option in _LOOP_DEFAULTS:
            llvm.set_option("", option)
