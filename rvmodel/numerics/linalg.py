"""The linear algebra of the Newton iteration: the tangent's block factorisation and
its solves (one error set, and LANES sets in lockstep, lanes last), and Gaussian
elimination with partial pivoting for a tangent the block factorisation cannot take.
"""

from __future__ import annotations

from rvmodel.numerics.jit import kernel, FAST, LANES, lanes_of

__all__ = ["solve_dense", "solve_dense_inplace", "factor_tangent", "solve_factored_tangent", "factor_tangent_lanes",
           "solve_factored_tangent_lanes", "CRANK_DOF0", "N_CRANK_DOFS", "GROUP_FIRST", "GROUP_SIZE", "GROUP_COLUMNS",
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
def _factor_group(M, first, size, B, S):
    """Factor one DOF group (``size`` DOFs from ``first``) that couples to the cranks only,
    and subtract its part from the crank system: S -= M_cg M_gg^-1 M_gc.

    Gauss-Jordan on [M_gg | M_gc | I] without pivoting: the block is dominated by its own
    contact stiffness, mass term and regularisation.  Returns False on a zero pivot."""
    for a in range(size):
        for k in range(size):
            B[a, k] = M[first + a, first + k]
            B[a, _INV + k] = 1.0 if a == k else 0.0
        for m in range(N_CRANK_DOFS):
            B[a, _W + m] = M[first + a, CRANK_DOF0 + m]
            B[a, _MCG + m] = M[CRANK_DOF0 + m, first + a]
    for col in range(size):
        pivot = B[col, col]
        if pivot == 0.0:
            return False
        inv = 1.0 / pivot
        for k in range(_MCG):
            B[col, k] *= inv
        for a in range(size):
            if a != col:
                factor = B[a, col]
                for k in range(_MCG):
                    B[a, k] -= factor * B[col, k]
    for m in range(N_CRANK_DOFS):
        for a in range(size):
            coupling = B[a, _MCG + m]
            for n in range(N_CRANK_DOFS):
                S[m, n] -= coupling * B[a, _W + n]
    return True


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
    for m in range(N_CRANK_DOFS):
        for n in range(N_CRANK_DOFS):
            S[m, n] = M[CRANK_DOF0 + m, CRANK_DOF0 + n]
    if not _factor_group(M, 0, 2, groups[0], S):
        return False
    if not _factor_group(M, 11, 3, groups[1], S):
        return False
    if not _factor_group(M, 14, 3, groups[2], S):
        return False
    if not _factor_group(M, 17, 3, groups[3], S):
        return False
    for col in range(N_CRANK_DOFS):
        biggest = 0.0
        for row in range(col, N_CRANK_DOFS):
            biggest = max(biggest, abs(S[row, col]))
        if not (abs(S[col, col]) >= CRANK_PIVOT_RATIO * biggest and biggest > 0.0):
            return False
        inv = 1.0 / S[col, col]
        for row in range(col + 1, N_CRANK_DOFS):
            S[row, col] *= inv
            factor = S[row, col]
            for k in range(col + 1, N_CRANK_DOFS):
                S[row, k] -= factor * S[col, k]
    return True


@kernel(fastmath=FAST)
def solve_factored_tangent(groups, S, y, x):
    """x = M^-1 y from the factors of :func:`factor_tangent` (y is left as it is)."""
    for g in range(4):
        first = GROUP_FIRST[g]
        for a in range(GROUP_SIZE[g]):
            z = 0.0
            for k in range(GROUP_SIZE[g]):
                z += groups[g, a, _INV + k] * y[first + k]
            x[first + a] = z  # z_g = M_gg^-1 y_g, kept in x until x_c is known
    for m in range(N_CRANK_DOFS):
        s = y[CRANK_DOF0 + m]
        for g in range(4):
            for a in range(GROUP_SIZE[g]):
                s -= groups[g, a, _MCG + m] * x[GROUP_FIRST[g] + a]
        for k in range(m):
            s -= S[m, k] * x[CRANK_DOF0 + k]
        x[CRANK_DOF0 + m] = s
    for m in range(N_CRANK_DOFS - 1, -1, -1):
        s = x[CRANK_DOF0 + m]
        for k in range(m + 1, N_CRANK_DOFS):
            s -= S[m, k] * x[CRANK_DOF0 + k]
        x[CRANK_DOF0 + m] = s / S[m, m]
    for g in range(4):
        first = GROUP_FIRST[g]
        for a in range(GROUP_SIZE[g]):
            s = x[first + a]
            for n in range(N_CRANK_DOFS):
                s -= groups[g, a, _W + n] * x[CRANK_DOF0 + n]
            x[first + a] = s



@kernel(fastmath=FAST, inline="always")
def _factor_group_lanes(M, first, size, B, S, ok, inv):
    """:func:`_factor_group` in every lane; a lane with a zero pivot gets
    ok = 0 (its factors are then not used)."""
    for a in range(size):
        for k in range(size):
            x = lanes_of(M[first + a, first + k])
            for l in range(LANES):
                B[a, k, l] = x[l]
                B[a, _INV + k, l] = 1.0 if a == k else 0.0
        for m in range(N_CRANK_DOFS):
            x = lanes_of(M[first + a, CRANK_DOF0 + m])
            y = lanes_of(M[CRANK_DOF0 + m, first + a])
            for l in range(LANES):
                B[a, _W + m, l] = x[l]
                B[a, _MCG + m, l] = y[l]
    for col in range(size):
        pivot = lanes_of(B[col, col])
        good = lanes_of(ok)
        for l in range(LANES):
            ok[l] = good[l] if pivot[l] != 0.0 else 0
            inv[l] = 1.0 / pivot[l] if pivot[l] != 0.0 else 0.0
        scale = lanes_of(inv)
        for k in range(_MCG):
            x = lanes_of(B[col, k])
            for l in range(LANES):
                B[col, k, l] = x[l] * scale[l]
        for a in range(size):
            if a != col:
                factor = lanes_of(B[a, col])
                for k in range(_MCG):
                    x = lanes_of(B[a, k])
                    y = lanes_of(B[col, k])
                    for l in range(LANES):
                        B[a, k, l] = x[l] - factor[l] * y[l]
    for m in range(N_CRANK_DOFS):
        for a in range(size):
            coupling = lanes_of(B[a, _MCG + m])
            for n in range(N_CRANK_DOFS):
                x = lanes_of(S[m, n])
                y = lanes_of(B[a, _W + n])
                for l in range(LANES):
                    S[m, n, l] = x[l] - coupling[l] * y[l]


@kernel(fastmath=FAST)
def factor_tangent_lanes(M, groups, S, ok, inv):
    """:func:`factor_tangent` in every lane: ``ok`` (L) is 0 in a lane
    whose pivots the block factorisation cannot take (it is solved alone, by pivoting);
    ``inv`` (L) is scratch."""
    for l in range(LANES):
        ok[l] = 1
    for m in range(N_CRANK_DOFS):
        for n in range(N_CRANK_DOFS):
            x = lanes_of(M[CRANK_DOF0 + m, CRANK_DOF0 + n])
            for l in range(LANES):
                S[m, n, l] = x[l]
    for g in range(4):
        _factor_group_lanes(M, GROUP_FIRST[g], GROUP_SIZE[g], groups[g], S, ok, inv)
    for col in range(N_CRANK_DOFS):
        biggest = lanes_of(S[col, col])
        for l in range(LANES):
            inv[l] = abs(biggest[l])
        for row in range(col + 1, N_CRANK_DOFS):
            x = lanes_of(S[row, col])
            y = lanes_of(inv)
            for l in range(LANES):
                inv[l] = max(y[l], abs(x[l]))
        pivot = lanes_of(S[col, col])
        largest = lanes_of(inv)
        good = lanes_of(ok)
        for l in range(LANES):
            fine = abs(pivot[l]) >= CRANK_PIVOT_RATIO * largest[l] and largest[l] > 0.0
            ok[l] = good[l] if fine else 0
            inv[l] = 1.0 / pivot[l] if fine else 0.0
        scale = lanes_of(inv)
        for row in range(col + 1, N_CRANK_DOFS):
            x = lanes_of(S[row, col])
            for l in range(LANES):
                S[row, col, l] = x[l] * scale[l]
            factor = lanes_of(S[row, col])
            for k in range(col + 1, N_CRANK_DOFS):
                x = lanes_of(S[row, k])
                y = lanes_of(S[col, k])
                for l in range(LANES):
                    S[row, k, l] = x[l] - factor[l] * y[l]
    return ok


@kernel(fastmath=FAST)
def solve_factored_tangent_lanes(groups, S, y, x):
    """x = M^-1 y in every lane, from the factors of :func:`factor_tangent_lanes`."""
    for g in range(4):
        first = GROUP_FIRST[g]
        for a in range(GROUP_SIZE[g]):
            for l in range(LANES):
                x[first + a, l] = 0.0
            for k in range(GROUP_SIZE[g]):
                z = lanes_of(x[first + a])
                w = lanes_of(groups[g, a, _INV + k])
                u = lanes_of(y[first + k])
                for l in range(LANES):
                    x[first + a, l] = z[l] + w[l] * u[l]
    for m in range(N_CRANK_DOFS):
        s = lanes_of(y[CRANK_DOF0 + m])
        for l in range(LANES):
            x[CRANK_DOF0 + m, l] = s[l]
        for g in range(4):
            for a in range(GROUP_SIZE[g]):
                z = lanes_of(x[CRANK_DOF0 + m])
                w = lanes_of(groups[g, a, _MCG + m])
                u = lanes_of(x[GROUP_FIRST[g] + a])
                for l in range(LANES):
                    x[CRANK_DOF0 + m, l] = z[l] - w[l] * u[l]
        for k in range(m):
            z = lanes_of(x[CRANK_DOF0 + m])
            w = lanes_of(S[m, k])
            u = lanes_of(x[CRANK_DOF0 + k])
            for l in range(LANES):
                x[CRANK_DOF0 + m, l] = z[l] - w[l] * u[l]
    for m in range(N_CRANK_DOFS - 1, -1, -1):
        for k in range(m + 1, N_CRANK_DOFS):
            z = lanes_of(x[CRANK_DOF0 + m])
            w = lanes_of(S[m, k])
            u = lanes_of(x[CRANK_DOF0 + k])
            for l in range(LANES):
                x[CRANK_DOF0 + m, l] = z[l] - w[l] * u[l]
        z = lanes_of(x[CRANK_DOF0 + m])
        w = lanes_of(S[m, m])
        for l in range(LANES):
            x[CRANK_DOF0 + m, l] = z[l] / w[l]
    for g in range(4):
        first = GROUP_FIRST[g]
        for a in range(GROUP_SIZE[g]):
            for n in range(N_CRANK_DOFS):
                z = lanes_of(x[first + a])
                w = lanes_of(groups[g, a, _W + n])
                u = lanes_of(x[CRANK_DOF0 + n])
                for l in range(LANES):
                    x[first + a, l] = z[l] - w[l] * u[l]

