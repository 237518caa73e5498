"""The numerics the solvers share, compiled with numba: nothing here knows a
reducer part by name beyond the element list's layout.

``jit``
    How kernels are compiled (the decorator, fast-math flags, bit helpers).
``cache``
    Where the compiled kernels live, and the one warm-up that fills the cache.
``warmup``
    The warm-up's entry point (run in a subprocess).
``assembly``
    Element forces and their exact tangent summed over the element list, the
    block factorisation of the tangent and the Newton iteration.
``lanes``
    The dynamic solver's Newton iteration for several error sets at once, one
    per SIMD lane.
"""
