"""The linear algebra of the Newton iteration: the tangent's block factorisation and
its solves (one error set, and LANES sets in lockstep, lanes last: one body for both,
:mod:`rvmodel.numerics.jit`), and Gaussian
elimination with partial pivoting for a tangent the block factorisation cannot take.
"""

from __future__ import annotations

from numba.cpython.unsafe.tuple import tuple_setitem

from rvmodel.numerics.jit import kernel, FAST, LANES, filled, lane_width, load, put

__all__ = ["solve_dense", "solve_dense_inplace", "factor_tangent", "solve_factored_tangent", "factor_tangent_lanes", "CRANK_DOF0", "N_CRANK_DOFS", "GROUP_FIRST", "GROUP_SIZE", "GROUP_COLUMNS",
           "CRANK_PIVOT_RATIO"]


@kernel()
def solve_dense(K, rhs, x):
    """x = K^-1 rhs by Gaussian elimination with partial pivoting (K, rhs copied).
    Returns False if K is singular to working precision."""
    return solve_dense_inplace(K.copy(), rhs.copy(), x)


@kernel()
def solve_dense_inplace(M, y, x):
    """As :func:`solve_dense`, overwriting M and y (the Newton loop's own work arrays)."""
    n = y.shape[0]
    for col in range(n):
        pivot = col
        best = abs(M[col, col])
        for r in range(col + 1, n):
            if abs(M[r, col]) > best:
                best = abs(M[r, col])
                pivot = r
        if best == 0.0:
            return False
        if pivot != col:
            for k in range(n):
                M[col, k], M[pivot, k] = M[pivot, k], M[col, k]
            y[col], y[pivot] = y[pivot], y[col]
        inv = 1.0 / M[col, col]
        for r in range(col + 1, n):
            factor = M[r, col] * inv
            if factor != 0.0:
                for k in range(col + 1, n):
                    M[r, k] -= factor * M[col, k]
                y[r] -= factor * y[col]
    for r in range(n - 1, -1, -1):
        s = y[r]
        for k in range(r + 1, n):
            s -= M[r, k] * x[k]
        x[r] = s / M[r, r]
    return True



# The tangent's block structure (see elements.py): the sun, each disc and the carrier couple
# to the cranks only, never to one another (the sun through the meshes, the discs through the
# cam bearings, the carrier through the crank bearings).  Eliminating these four groups leaves
# a 9 x 9 system on the crank DOFs.
CRANK_DOF0, N_CRANK_DOFS = 2, 9
GROUP_FIRST = (0, 11, 14, 17)  # sun, disc 1, disc 2, carrier
GROUP_SIZE = (2, 3, 3, 3)
# a group's factor (3, 24): [I | W = M_gg^-1 M_gc | M_gg^-1 | M_cg^T]
_W, _INV, _MCG, GROUP_COLUMNS = 3, 12, 15, 24
CRANK_PIVOT_RATIO = 1e-6  # smallest pivot of the crank system, relative to its column


@kernel(fastmath=FAST, inline="always")
def _factor_group(M, first, size, B, S, good):
    """Factor one DOF group (``size`` DOFs from ``first``) that couples to the cranks only,
    and subtract its part from the crank system: S -= M_cg M_gg^-1 M_gc, in every lane.

    Gauss-Jordan on [M_gg | M_gc | I] without pivoting: the block is dominated by its own
    contact stiffness, mass term and regularisation.  ``good`` holds each lane's verdict
    so far (1: factored); returned with 0 in the lanes with a zero pivot (their factors
    are then not used)."""
    L = len(good)
    for a in range(size):
        for k in range(size):
            x = load(M, (first + a, first + k))
            for l in range(L):
                put(B, (a, k), l, x[l])
                put(B, (a, _INV + k), l, 1.0 if a == k else 0.0)
        for m in range(N_CRANK_DOFS):
            x = load(M, (first + a, CRANK_DOF0 + m))
            y = load(M, (CRANK_DOF0 + m, first + a))
            for l in range(L):
                put(B, (a, _W + m), l, x[l])
                put(B, (a, _MCG + m), l, y[l])
    for col in range(size):
        pivot = load(B, (col, col))
        scale = pivot
        for l in range(L):
            good = tuple_setitem(good, l, good[l] if pivot[l] != 0.0 else 0)
            scale = tuple_setitem(scale, l, 1.0 / pivot[l] if pivot[l] != 0.0 else 0.0)
        for k in range(_MCG):
            x = load(B, (col, k))
            for l in range(L):
                put(B, (col, k), l, x[l] * scale[l])
        for a in range(size):
            if a != col:
                factor = load(B, (a, col))
                for k in range(_MCG):
                    x = load(B, (a, k))
                    y = load(B, (col, k))
                    for l in range(L):
                        put(B, (a, k), l, x[l] - factor[l] * y[l])
    for m in range(N_CRANK_DOFS):
        for a in range(size):
            coupling = load(B, (a, _MCG + m))
            for n in range(N_CRANK_DOFS):
                x = load(S, (m, n))
                y = load(B, (a, _W + n))
                for l in range(L):
                    put(S, (m, n), l, x[l] - coupling[l] * y[l])
    return good


@kernel(fastmath=FAST, inline="always")
def _factor_blocks(M, groups, S):
    """The body of :func:`factor_tangent` and :func:`factor_tangent_lanes`, for one error
    set (M (n, n), groups (4, 3, 24), S (9, 9)) or LANES sets (each with a lane axis last):
    returns each lane's verdict (1: factored, 0: a pivot the block factorisation cannot
    take).  A lane's arithmetic is the same in both layouts; a lane with a bad pivot goes
    on with a zero in its place, its factors then unused."""
    good = filled(S, 2, 1)
    L = len(good)
    for m in range(N_CRANK_DOFS):
        for n in range(N_CRANK_DOFS):
            x = load(M, (CRANK_DOF0 + m, CRANK_DOF0 + n))
            for l in range(L):
                put(S, (m, n), l, x[l])
    for g in range(4):
        good = _factor_group(M, GROUP_FIRST[g], GROUP_SIZE[g], groups[g], S, good)
    for col in range(N_CRANK_DOFS):
        biggest = load(S, (col, col))
        for l in range(L):
            biggest = tuple_setitem(biggest, l, abs(biggest[l]))
        for row in range(col + 1, N_CRANK_DOFS):
            x = load(S, (row, col))
            for l in range(L):
                biggest = tuple_setitem(biggest, l, max(biggest[l], abs(x[l])))
        pivot = load(S, (col, col))
        scale = pivot
        for l in range(L):
            fine = abs(pivot[l]) >= CRANK_PIVOT_RATIO * biggest[l] and biggest[l] > 0.0
            good = tuple_setitem(good, l, good[l] if fine else 0)
            scale = tuple_setitem(scale, l, 1.0 / pivot[l] if fine else 0.0)
        for row in range(col + 1, N_CRANK_DOFS):
            x = load(S, (row, col))
            for l in range(L):
                put(S, (row, col), l, x[l] * scale[l])
            factor = load(S, (row, col))
            for k in range(col + 1, N_CRANK_DOFS):
                x = load(S, (row, k))
                y = load(S, (col, k))
                for l in range(L):
                    put(S, (row, k), l, x[l] - factor[l] * y[l])
    return good


@kernel(fastmath=FAST)
def factor_tangent(M, groups, S):
    """Factor the model's 20 x 20 tangent M (symmetric or not) by its block structure.

    The sun, disc and carrier groups are eliminated onto the cranks (:func:`_factor_group`,
    factors in ``groups`` (4, 3, 24)) and the 9 x 9 crank system ``S`` is LU-factored in
    place in the natural order.  That order is stable here: S is the Schur complement of a
    tangent whose symmetric part is positive definite (elastic stiffness, Newmark mass
    term, regularisation; damping adds a small unsymmetric part).  Should a pivot fall
    below ``CRANK_PIVOT_RATIO`` of its column, this returns False and the caller solves
    by Gaussian elimination with partial pivoting instead.  About a third of the work of
    a dense factorisation, and the factors serve any number of right-hand sides
    (:func:`solve_factored_tangent`).  M is left as it is.
    """
    return _factor_blocks(M, groups, S)[0] != 0


@kernel(fastmath=FAST)
def factor_tangent_lanes(M, groups, S, ok):
    """:func:`factor_tangent` in every lane (M (n, n, L), groups (4, 3, 24, L), S (9, 9, L)):
    ``ok`` (L) is 0 in a lane whose pivots the block factorisation cannot take (it is
    solved alone, by pivoting), 1 elsewhere."""
    good = _factor_blocks(M, groups, S)
    for l in range(LANES):
        ok[l] = good[l]
    return ok


@kernel(fastmath=FAST)
def solve_factored_tangent(groups, S, y, x):
    """x = M^-1 y from the factors of :func:`factor_tangent` (y is left as it is), for one
    error set (y, x (n)) or, from those of :func:`factor_tangent_lanes`, in every lane
    (y, x (n, L)).  Each entry of x is summed in registers (a tuple of its lanes) and
    stored once."""
    L = lane_width(y, 1)
    for g in range(4):
        first = GROUP_FIRST[g]
        for a in range(GROUP_SIZE[g]):
            z = filled(y, 1, 0.0)
            for k in range(GROUP_SIZE[g]):
                w = load(groups, (g, a, _INV + k))
                u = load(y, first + k)
                for l in range(L):
                    z = tuple_setitem(z, l, z[l] + w[l] * u[l])
            for l in range(L):
                put(x, first + a, l, z[l])  # z_g = M_gg^-1 y_g, kept in x until x_c is known
    for m in range(N_CRANK_DOFS):
        s = load(y, CRANK_DOF0 + m)
        for g in range(4):
            for a in range(GROUP_SIZE[g]):
                w = load(groups, (g, a, _MCG + m))
                u = load(x, GROUP_FIRST[g] + a)
                for l in range(L):
                    s = tuple_setitem(s, l, s[l] - w[l] * u[l])
        for k in range(m):
            w = load(S, (m, k))
            u = load(x, CRANK_DOF0 + k)
            for l in range(L):
                s = tuple_setitem(s, l, s[l] - w[l] * u[l])
        for l in range(L):
            put(x, CRANK_DOF0 + m, l, s[l])
    for m in range(N_CRANK_DOFS - 1, -1, -1):
        s = load(x, CRANK_DOF0 + m)
        for k in range(m + 1, N_CRANK_DOFS):
            w = load(S, (m, k))
            u = load(x, CRANK_DOF0 + k)
            for l in range(L):
                s = tuple_setitem(s, l, s[l] - w[l] * u[l])
        w = load(S, (m, m))
        for l in range(L):
            put(x, CRANK_DOF0 + m, l, s[l] / w[l])
    for g in range(4):
        first = GROUP_FIRST[g]
        for a in range(GROUP_SIZE[g]):
            s = load(x, first + a)
            for n in range(N_CRANK_DOFS):
                w = load(groups, (g, a, _W + n))
                u = load(x, CRANK_DOF0 + n)
                for l in range(L):
                    s = tuple_setitem(s, l, s[l] - w[l] * u[l])
            for l in range(L):
                put(x, first + a, l, s[l])
