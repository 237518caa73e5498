"""Element forces and their tangent, assembled over the element list, and the
Newton iteration that both solvers use (numba-compiled: this is the hot loop).

Force laws (SI):

* linear: f = k g
* Palmgren: f = (C g)^(10/9) for g > 0, the closed form of the source's secant
  law k = C P^0.1 (spec section 3); its tangent (10/9) f / g vanishes at
  first contact.

Damping (dynamic solver only): a damper per element, acting while in contact,
c = 2 zeta sqrt(k_t m_eq) s(p / p_ramp), with k_t the tangent stiffness, m_eq
the element's reduced mass and s the smoothstep ramp over the first p_ramp of
penetration.  It acts on the full gap rate (a q' + a' q + b').  The total
element force is clamped at >= 0: a damper never pulls two bodies together.

The tangent returned is the exact derivative of the residual (including the
Newmark velocity's dependence on the displacement, dq'/dq = c1), so that
Newton converges quadratically to the tight tolerances finite differences need.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel, FAST, high_word, from_high_word, unsigned_index

from .elements import (SCALAR, LINEAR, PALMGREN_PER_AXIS, SERIES0, DISC_DOF0, N_PINS, N_PIN_CONTACTS, PIN0, CARRIER_BEARING,
                       CRANK_BEARING0, N_DISCS, N_CRANKS, N_MESHES, MESH0, SUN_SUPPORT)

__all__ = ["inverse_root18", "root18_guess", "ROOT18_GUESS_ERROR", "force_law", "internal_force", "residual",
           "reduced_masses", "solve_dense", "newton_solve", "newton_workspace", "NEWTON_CONVERGED", "NEWTON_MAX_ITER",
           "NEWTON_LINE_SEARCH_FAILED", "NEWTON_NOT_FINITE"]

NEWTON_CONVERGED, NEWTON_MAX_ITER, NEWTON_LINE_SEARCH_FAILED, NEWTON_NOT_FINITE = 0, 1, 2, 3


# x^(-1/18) from the IEEE bits: bits(x) / -18 + (19/18) 1023 2^52, less 0.05 2^52, is within 3.4 %
# of it for every normal x > 0.  It is taken on the upper 32-bit words (2^52 -> 2^20): the lower
# word shifts the guess by < 2^-20.  Most of that error comes from reading the guess's own mantissa
# as linear in the root's logarithm; a quadratic in the top 20 bits of that mantissa, t in [0, 1),
# takes it to 0.49 % (fitted by reweighted least squares to its largest error over a period of the
# pattern, 18 binades of x; a test checks the bound).
_ROOT18_MAGIC = (19.0 / 18.0) * 1023.0 * 1048576.0 - 0.05 * 1048576.0
_MANTISSA_BITS = np.int32(0xFFFFF)
_T = 1.0 / 1048576.0  # t = (mantissa bits) 2^-20
_GUESS_C0, _GUESS_C1, _GUESS_C2 = 1.0297369442108197, -0.2343402523462252 * _T, 0.24229621871622942 * _T * _T
ROOT18_GUESS_ERROR = 4.92e-3
_A = 1.0 / 18.0
_Q1, _Q2 = _A, _A * (_A + 1.0) / 2.0
_Q3 = _Q2 * (_A + 2.0) / 3.0
_Q4 = _Q3 * (_A + 3.0) / 4.0


@kernel(fastmath=FAST, inline="always")
def _root18_residual(y, x):
    y2 = y * y
    y4 = y2 * y2
    y8 = y4 * y4
    return 1.0 - x * (y8 * y8 * y2)


@kernel(fastmath=FAST, inline="always")
def root18_guess(x):
    """x^(-1/18) to ROOT18_GUESS_ERROR (relative) for a normal float x > 0: the bit-level
    guess (:data:`_ROOT18_MAGIC`) times a quadratic in its own mantissa.  Only int32 and
    float64 operations, which run on SIMD lanes without AVX-512 (rvmodel/_jit.py)."""
    word = np.int32(_ROOT18_MAGIC - float(high_word(x)) * (1.0 / 18.0))
    t = float(word & _MANTISSA_BITS)
    return from_high_word(word) * (_GUESS_C0 + t * (_GUESS_C1 + t * _GUESS_C2))


@kernel(fastmath=FAST, inline="always")
def inverse_root18(x):
    """x^(-1/18) for a normal float x > 0, to 2 ulp, with no division and no libm call
    (so that the loop over the pins runs on SIMD lanes and is not held up by the divider).

    The Palmgren law's powers are all powers of it: with y = x^(-1/18),
    x^(1/9) = x y^16, x^(-8/9) = y^16, x^(1/18) = x y^17, x^(-17/18) = y^17.
    From the guess of :func:`root18_guess` (0.49 %), a step of the series
    y (1 - r)^(-1/18), r = 1 - x y^18 (about -18 times the relative error e), to
    fourth order leaves about Q5 r^5 = 1e-7, and one to second order then leaves
    Q3 r^3, far below rounding (a test checks every binade).  The bare bit-level guess
    (3.4 %) needed a Newton step before two fourth-order steps: eight more operations
    per root, and a loop over contacts of the pins' kind took 1.14x the time.
    """
    y = root18_guess(x)
    r = _root18_residual(y, x)
    y = y + y * (r * (_Q1 + r * (_Q2 + r * (_Q3 + r * _Q4))))
    r = _root18_residual(y, x)
    return y + y * (r * (_Q1 + r * _Q2))


@kernel()
def force_law(law, constant, p):
    """Force, tangent and second derivative of a force law at penetration p > 0."""
    if law == LINEAR:
        return constant * p, constant, 0.0
    x = constant * p
    y16 = _power16(inverse_root18(x))
    ninth = x * y16  # x^(1/9)
    return x * ninth, (10.0 / 9.0) * constant * ninth, (10.0 / 81.0) * constant * constant * y16


@kernel(fastmath=FAST, inline="always")
def _power16(y):
    y2 = y * y
    y4 = y2 * y2
    y8 = y4 * y4
    return y8 * y8


@kernel(fastmath=FAST, inline="always")
def palmgren_contact(constant, p, m_eq, zeta, ramp_depth, damping):
    """The Palmgren law at penetration p > 0: force f = (C p)^(10/9), its slope fp, and
    the contact's damper c = 2 zeta sqrt(fp m_eq) s(p / ramp_depth) with dc/dp (both 0
    without damping), all from one inverse root and one square root, with no division.

    With x = C p and y = x^(-1/18): sqrt(fp m_eq) = S x y^17 and
    (dfp/dp) m_eq / (2 sqrt(fp m_eq)) = (C S / 18) y^17, where S = sqrt((10/9) C m_eq).
    """
    return palmgren_from_root(constant, p, inverse_root18(constant * p), m_eq, zeta, ramp_depth, damping)


@kernel(fastmath=FAST, inline="always")
def palmgren_from_root(constant, p, y, m_eq, zeta, ramp_depth, damping):
    """:func:`palmgren_contact` given its inverse root y = (C p)^(-1/18), for a loop that
    computes the roots of all its contacts first (:func:`_pin_contacts`)."""
    x = constant * p
    y16 = _power16(y)
    ninth = x * y16  # x^(1/9)
    f = x * ninth
    fp = (10.0 / 9.0) * constant * ninth
    if not damping:
        return f, fp, 0.0, 0.0
    ramp = p / ramp_depth
    inside = ramp < 1.0
    s = ramp * ramp * (3.0 - 2.0 * ramp) if inside else 1.0
    ds = 6.0 * ramp * (1.0 - ramp) / ramp_depth if inside else 0.0
    scale = math.sqrt((10.0 / 9.0) * constant * m_eq)
    y17 = y16 * y
    root = scale * x * y17  # sqrt(fp m_eq)
    c = 2.0 * zeta * root * s
    dc = 2.0 * zeta * ((constant * scale / 18.0) * y17 * s + root * ds)
    return f, fp, c, dc


@kernel(fastmath=FAST, inline="always")
def series_palmgren(constant, series, p, m_eq, zeta, ramp_depth, damping):
    """A Palmgren contact in series with a linear spring of stiffness ``series`` (N/m), at
    total penetration p > 0: (f, slope df/dp, c, dc/dp, elastic energy), the damper as
    :func:`palmgren_contact`'s on the series law's slope.

    The contact's own penetration x solves h(x) = x + (C x)^(10/9) / k - p = 0, h convex
    and increasing: Newton from an upper bound, min(p, (k p)^0.9 / C), stays above the
    root and converges to it monotonically and quadratically.  Then f = (C x)^(10/9), the
    slope is the two stiffnesses in series, f_x k / (f_x + k), and the energy the two
    springs' (9/19) f x + f^2 / (2 k).  No closed form exists; this is exact to rounding.
    """
    k = series
    x = min(p, (k * p) ** 0.9 / constant)
    for _ in range(40):
        u = constant * x
        ninth = u * _power16(inverse_root18(u))
        step = (x + u * ninth / k - p) / (1.0 + (10.0 / 9.0) * constant * ninth / k)
        x = x - step
        if step <= 1e-15 * x:
            break
    u = constant * x
    y16 = _power16(inverse_root18(u))
    ninth = u * y16
    f = u * ninth
    fx = (10.0 / 9.0) * constant * ninth
    share = k / (fx + k)  # dx/dp
    slope = fx * share
    energy = (9.0 / 19.0) * f * x + 0.5 * f * f / k
    if not damping:
        return f, slope, 0.0, 0.0, energy
    ramp = p / ramp_depth
    inside = ramp < 1.0
    s = ramp * ramp * (3.0 - 2.0 * ramp) if inside else 1.0
    ds = 6.0 * ramp * (1.0 - ramp) / ramp_depth if inside else 0.0
    root = math.sqrt(slope * m_eq)
    dslope = share * share * share * (10.0 / 81.0) * constant * constant * y16  # d slope / dp
    c = 2.0 * zeta * root * s
    dc = 2.0 * zeta * (0.5 * m_eq * dslope / root * s + root * ds)
    return f, slope, c, dc, energy


@kernel(fastmath=FAST)
def reduced_masses(A, pins, kind, dofs, n_local, inverse_mass, out):
    """m_eq = 1 / (a^T M^-1 a) for scalar elements; for vector elements the
    direction average 2 / trace(A M^-1 A^T), so that damping depends on the
    penetration only (see docs/model.md).  The pin contacts' rows are read from
    ``pins`` (as in :func:`internal_force`)."""
    for j in range(N_DISCS):
        d = dofs[PIN0 + 40 * j, 0]
        mx, my, mu = inverse_mass[d], inverse_mass[d + 1], inverse_mass[d + 2]
        for k in range(40 * j, 40 * j + 40):
            e = unsigned_index(k)
            total = pins[0, e] * pins[0, e] * mx + pins[1, e] * pins[1, e] * my + pins[2, e] * pins[2, e] * mu
            out[unsigned_index(PIN0 + k)] = 1.0 / total if total > 0.0 else 0.0
    for e in range(A.shape[0]):
        if PIN0 <= e < CARRIER_BEARING:
            continue
        total = 0.0
        rows = 1 if kind[e] == SCALAR else 2
        for r in range(rows):
            for m in range(n_local[e]):
                total += A[e, r, m] * A[e, r, m] * inverse_mass[dofs[e, m]]
        out[e] = rows / total if total > 0.0 else 0.0


@kernel(fastmath=FAST, inline="always")
def _pin_contacts(j, q, v, c1, pins, offsets, pin_rates, offset_rates, constant, m_eq, zeta, ramp_depth, damping,
                  want_tangent, F, K, first, count, scratch):
    """Add the 40 Palmgren contacts of disc j to F (and K); returns their elastic energy
    (0 with damping, where it is not needed).

    ``pins`` (4, 80): the gap row of every pin contact, n_x, n_y, lever (on the
    disc's x, y, u) in its first three rows; ``offsets`` (80) the gap offsets b (the
    fourth row of pins, or of another error set's: the rows are the same for all);
    ``pin_rates``, ``offset_rates`` their time derivatives.
    ``first``, ``count``: only the disc's pins first, first + 1, ..., first + count - 1
    (counted round the disc, from 0 to 39) are evaluated, the window of
    :func:`rvmodel.lanes.pin_window`; the others must be free (a gap below 0), where
    they add nothing.  0, N_PINS: every pin.
    The loops are written branch-free (selects, no libm calls) so that LLVM runs
    them on SIMD lanes: the pins are most of the model's elements.  They are two:
    the gaps and the Palmgren roots first, into ``scratch`` (2, 80: rows gap and
    root, by pin contact), then the forces.  The root is a chain of some thirty
    dependent operations, and a loop that carries it with the rest of a contact's
    work holds few pins in flight at a time; split, the same work took 0.98x the
    time of a dynamic batch (A/B, docs/model.md).
    """
    d0 = DISC_DOF0 + 3 * j
    q0, q1, q2 = q[d0], q[d0 + 1], q[d0 + 2]
    v0, v1, v2 = v[d0], v[d0 + 1], v[d0 + 2]
    energy = 0.0
    f0 = f1 = f2 = 0.0
    k00 = k01 = k02 = k10 = k11 = k12 = k20 = k21 = k22 = 0.0
    # a window that passes pin 39 is two runs of pins: first to 39, then 0 onwards
    wrapped = max(first + count - N_PINS, 0)
    for run in range(2 if wrapped > 0 else 1):
        start = N_PINS * j + (first if run == 0 else 0)
        stop = start + (count - wrapped if run == 0 else wrapped)
        for k in range(start, stop):
            # unsigned: with a signed index and the window's bounds unknown at compile
            # time, LLVM loaded the pin arrays element by element (rvmodel/_jit.py)
            e = unsigned_index(k)
            g = offsets[e] + pins[0, e] * q0 + pins[1, e] * q1 + pins[2, e] * q2
            scratch[0, e] = g
            # 1.0: a harmless stand-in where the pin is free
            scratch[1, e] = inverse_root18(constant[e] * (g if g > 0.0 else 1.0))
        for k in range(start, stop):
            e = unsigned_index(k)
            a0, a1, a2 = pins[0, e], pins[1, e], pins[2, e]
            g = scratch[0, e]
            touching = g > 0.0
            p = g if touching else 1.0
            phi, fp, c, dc = palmgren_from_root(constant[e], p, scratch[1, e], m_eq[e], zeta, ramp_depth, damping)
            if damping:
                e0, e1, e2 = pin_rates[0, e], pin_rates[1, e], pin_rates[2, e]
                gdot = offset_rates[e] + a0 * v0 + a1 * v1 + a2 * v2 + e0 * q0 + e1 * q1 + e2 * q2
                phi += c * gdot
                touching = touching & (phi > 0.0)
                slope = fp + dc * gdot
                r0 = slope * a0 + c * (c1 * a0 + e0)
                r1 = slope * a1 + c * (c1 * a1 + e1)
                r2 = slope * a2 + c * (c1 * a2 + e2)
            else:
                # the energy is the line search's potential, which only the undamped solve has
                energy += (9.0 / 19.0) * phi * p if touching else 0.0
                r0, r1, r2 = fp * a0, fp * a1, fp * a2
            if not touching:
                phi = r0 = r1 = r2 = 0.0
            f0 += phi * a0
            f1 += phi * a1
            f2 += phi * a2
            k00 += a0 * r0
            k01 += a0 * r1
            k02 += a0 * r2
            k10 += a1 * r0
            k11 += a1 * r1
            k12 += a1 * r2
            k20 += a2 * r0
            k21 += a2 * r1
            k22 += a2 * r2
    F[d0] += f0
    F[d0 + 1] += f1
    F[d0 + 2] += f2
    if want_tangent:
        K[d0, d0] += k00
        K[d0, d0 + 1] += k01
        K[d0, d0 + 2] += k02
        K[d0 + 1, d0] += k10
        K[d0 + 1, d0 + 1] += k11
        K[d0 + 1, d0 + 2] += k12
        K[d0 + 2, d0] += k20
        K[d0 + 2, d0 + 1] += k21
        K[d0 + 2, d0 + 2] += k22
    return energy


@kernel(fastmath=FAST, inline="always")
def _add_outer(K, dofs, e, A, G, nl):
    """K[d_m, d_k] += sum_r A[e, r, m] G[r, k] over the vector element's nl local DOFs."""
    for m in range(nl):
        dm = dofs[e, m]
        for k in range(nl):
            K[dm, dofs[e, k]] += A[e, 0, m] * G[0, k] + A[e, 1, m] * G[1, k]


@kernel(fastmath=FAST, inline="always")
def _add_element_tangent(K, dofs, e, A, G, nl):
    """K += A_e^T G_e for a vector element, with its size known to the compiler (it
    unrolls the loops): 6 (cam bearings), 5 (crank bearings) or 2 DOFs."""
    if nl == 6:
        _add_outer(K, dofs, e, A, G, 6)
    elif nl == 5:
        _add_outer(K, dofs, e, A, G, 5)
    else:
        _add_outer(K, dofs, e, A, G, 2)


@kernel(fastmath=FAST)
def internal_force(q, v, c1, A, b, Adot, bdot, pins, pin_rates, table, m_eq, zeta, ramp_depth, regularisation,
                   damping, want_tangent, F, K, work):
    """F = sum over elements of the generalised element force (+ regularisation);
    K = dF/dq, with v = v(q) of slope c1 (0 in statics).  Returns the elastic energy
    (regularisation included; damping is not conservative and has none, and with
    damping on the elements' energy is not computed: 0 is returned for it).

    The pin contacts are read from ``pins`` / ``pin_rates`` (see :func:`_pin_contacts`),
    every other element from its rows of A, b, Adot, bdot.  ``table`` is
    :meth:`rvmodel.elements.ElementTable.arrays`; the kernels take the element groups
    in the order elements.py lays them out (sun support and meshes, bearings, pins).
    ``work`` is the assembly's scratch (:func:`element_workspace`), passed in so that a
    residual allocates nothing: a heap array per call cost 6 % of a dynamic step.  The
    pins use its first two rows before the bearings do.
    A kernel of its own, which :func:`residual` calls (inlined, it made numba's inlining
    pass take most of a residual's compile time); from Python, call
    :meth:`rvmodel.model.ReducerModel.internal`, the solvers' way in through :func:`residual`.
    """
    kind, law, constant, clearance, compression_only, dofs, n_local = table
    n = q.shape[0]
    energy = 0.0
    for i in range(n):
        F[i] = regularisation[i] * q[i]
        energy += 0.5 * regularisation[i] * q[i] * q[i]
    if want_tangent:
        K[:, :] = 0.0
        for i in range(n):
            K[i, i] = regularisation[i]
    pin_constant, pin_m_eq = constant[PIN0:CARRIER_BEARING], m_eq[PIN0:CARRIER_BEARING]
    for j in range(N_DISCS):
        # the loop compiled for each case, with the flags constant: it drops what it does not need
        if damping and want_tangent:
            _pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth, True, True, F, K, 0, N_PINS, work)
        elif damping:
            _pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth, True, False, F, K, 0, N_PINS, work)
        elif want_tangent:
            energy += _pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth,
                                    False, True, F, K, 0, N_PINS, work)
        else:
            energy += _pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth,
                                    False, False, F, K, 0, N_PINS, work)
    energy += _bearings(q, v, c1, A, b, Adot, bdot, table, m_eq, zeta, ramp_depth, damping, want_tangent, F, K,
                        work)
    energy += _sun_support(q, v, c1, A, b, Adot, bdot, table, m_eq, zeta, damping, want_tangent, F, K, work)
    energy += _meshes(q, v, c1, A, b, Adot, bdot, table, m_eq, zeta, ramp_depth, damping, want_tangent, F, K, work)
    return energy


@kernel(fastmath=FAST, inline="always")
def _vector_gap(e, nl, q, v, A, b, Adot, bdot, dofs, damping):
    """The gap vector d = A q + b of vector element e (nl local DOFs) and, with damping,
    its rate w = A q' + A' q + b' (0 without)."""
    dx = b[e, 0]
    dy = b[e, 1]
    wx = bdot[e, 0] if damping else 0.0
    wy = bdot[e, 1] if damping else 0.0
    for m in range(nl):
        qm = q[dofs[e, m]]
        dx += A[e, 0, m] * qm
        dy += A[e, 1, m] * qm
        if damping:
            vm = v[dofs[e, m]]
            wx += A[e, 0, m] * vm + Adot[e, 0, m] * qm
            wy += A[e, 1, m] * vm + Adot[e, 1, m] * qm
    return dx, dy, wx, wy


@kernel(fastmath=FAST, inline="always")
def _sun_support(q, v, c1, A, b, Adot, bdot, table, m_eq, zeta, damping, want_tangent, F, K, work):
    """Add the sun support, a plain linear spring on the sun's x, y (F = k d + c w, always
    engaged), to F (and K); returns its elastic energy (0 with damping)."""
    kind, law, constant, clearance, compression_only, dofs, n_local = table
    e = SUN_SUPPORT
    dx, dy, wx, wy = _vector_gap(e, 2, q, v, A, b, Adot, bdot, dofs, damping)
    k = constant[e]
    c = 2.0 * zeta * math.sqrt(k * m_eq[e]) if damping else 0.0
    fx = k * dx + c * wx
    fy = k * dy + c * wy
    for m in range(2):
        F[dofs[e, m]] += A[e, 0, m] * fx + A[e, 1, m] * fy
    if want_tangent:
        G = work[_G0:_G0 + 2]
        for r in range(2):
            for m in range(2):
                G[r, m] = k * A[e, r, m]
                if damping:
                    G[r, m] += c * (c1 * A[e, r, m] + Adot[e, r, m])
        _add_outer(K, dofs, e, A, G, 2)
    return 0.0 if damping else 0.5 * k * (dx * dx + dy * dy)


@kernel(fastmath=FAST, inline="always")
def bearing_law(dx, dy, wx, wy, clearance, constant, m_eq, zeta, ramp_depth, damping, per_axis):
    """The force of a Palmgren bearing with a dead zone (:func:`_bearing_law`)."""
    return _bearing_law(dx, dy, wx, wy, clearance, constant, 0.0, m_eq, zeta, ramp_depth, damping, per_axis, False)


@kernel(fastmath=FAST, inline="always")
def bearing_series_law(dx, dy, wx, wy, clearance, constant, series, m_eq, zeta, ramp_depth, damping, per_axis):
    """:func:`bearing_law` for a bearing in series with a linear spring of stiffness
    ``series`` (N/m, along the force; :func:`series_palmgren`)."""
    return _bearing_law(dx, dy, wx, wy, clearance, constant, series, m_eq, zeta, ramp_depth, damping, per_axis, True)


@kernel(fastmath=FAST, inline="always")
def _bearing_law(dx, dy, wx, wy, clearance, constant, series, m_eq, zeta, ramp_depth, damping, per_axis,
                 with_series):
    """The body of :func:`bearing_law` and :func:`bearing_series_law` (``with_series`` a
    constant at each call, so the compiler drops the other's law).

    The force of a Palmgren bearing with a dead zone of half-width the clearance, from
    its gap vector d (rate w): (phi, nx, ny, j00, j01, j10, j11, c, energy).

    The dead zone is circular (the physics: the bearing is free while |d| <= delta), or,
    with ``per_axis``, the square +-delta on each fixed axis of the source's literal reading
    (docs/model.md, "The source study's open readings"): the gap that loads the bearing is
    then e = (s(dx), s(dy)) with s(x) = sign(x) max(|x| - delta, 0), the same as the
    circular one along an axis and up to sqrt(2) delta later along a diagonal.

    phi is the force along the normal n = e / |e| (e = d less the circular dead zone's
    radius, or the per-axis e above; 0 where the bearing is free or its damper would pull),
    J = dF_vec/dd its 2 x 2 tangent, c the damper (dF_vec/dw = c n n^T), energy the elastic
    energy (0 with damping).  Written branch-free (selects) so that several bearings, or
    several error sets, run side by side on SIMD lanes; J and c are 0 where phi is.
    """
    # per axis, e = D (d - delta sign(d)) with D = diag(sx, sy) the axes outside their dead
    # band: the circular law of e, with the rate D w, and its tangent times D.  Where an
    # axis is inside its band, e's component and n's are 0 there, so c n n^T D = c n n^T.
    sx = abs(dx) > clearance
    sy = abs(dy) > clearance
    ex = math.copysign(abs(dx) - clearance, dx) if sx else 0.0
    ey = math.copysign(abs(dy) - clearance, dy) if sy else 0.0
    if per_axis:
        dx, dy = ex, ey
        wx = wx if sx else 0.0
        wy = wy if sy else 0.0
        clearance = 0.0
    radius = math.sqrt(dx * dx + dy * dy)
    touching = radius > clearance
    p = radius - clearance if touching else 1.0  # a harmless stand-in where the bearing is free
    reach = radius if touching else 1.0
    nx = dx / reach
    ny = dy / reach
    energy = 0.0
    if with_series:
        f, fp, c, dc, elastic = series_palmgren(constant, series, p, m_eq, zeta, ramp_depth, damping)
        if not damping:
            energy = elastic if touching else 0.0
    else:
        f, fp, c, dc = palmgren_contact(constant, p, m_eq, zeta, ramp_depth, damping)
        if not damping:
            energy = (9.0 / 19.0) * f * p if touching else 0.0
    phi = f
    pdot = 0.0
    if damping:
        pdot = nx * wx + ny * wy
        phi += c * pdot
        touching = touching & (phi > 0.0)
    # dF_vec/dd = n (x) [(fp + dc pdot) n + c P w / r] + phi P / r,  P = I - n n^T = t t^T
    tx, ty = -ny, nx
    wt = (tx * wx + ty * wy) / reach
    a_n = fp + dc * pdot
    j00 = nx * (a_n * nx + c * wt * tx) + phi * tx * tx / reach
    j01 = nx * (a_n * ny + c * wt * ty) + phi * tx * ty / reach
    j10 = ny * (a_n * nx + c * wt * tx) + phi * ty * tx / reach
    j11 = ny * (a_n * ny + c * wt * ty) + phi * ty * ty / reach
    if per_axis:
        if not sx:
            j00 = j10 = 0.0
        if not sy:
            j01 = j11 = 0.0
    if not touching:
        phi = j00 = j01 = j10 = j11 = c = 0.0
    return phi, nx, ny, j00, j01, j10, j11, c, energy


@kernel(fastmath=FAST, inline="always")
def mesh_law(g, gdot, k, m_eq, zeta, ramp_depth, damping):
    """The force of a linear, compression-only mesh at gap g (rate gdot), with the damper
    c = 2 zeta sqrt(k m_eq) s(g / ramp) of the module docstring written out for the linear
    law (f'' = 0): (touching, phi, slope = dphi/dg, c, energy), phi = slope = c = 0
    where the mesh is open or its damper would pull (branch-free, as :func:`bearing_law`)."""
    touching = g > 0.0
    phi = k * g
    slope = k
    c = 0.0
    energy = 0.0
    if damping:
        x = min(max(g, 0.0) / ramp_depth, 1.0)
        root = 2.0 * zeta * math.sqrt(k * m_eq)
        c = root * x * x * (3.0 - 2.0 * x)
        phi += c * gdot
        touching = touching & (phi > 0.0)
        slope += root * 6.0 * x * (1.0 - x) / ramp_depth * gdot
    else:
        energy = 0.5 * phi * g if touching else 0.0
    if not touching:
        phi = slope = c = 0.0
    return touching, phi, slope, c, energy


@kernel(fastmath=FAST, inline="always")
def _meshes(q, v, c1, A, b, Adot, bdot, table, m_eq, zeta, ramp_depth, damping, want_tangent, F, K, work):
    """Add the sun-planet meshes to F (and K); returns their elastic energy (0 with damping).

    Each flank (drive and back, elements.py) is a linear, compression-only spring along
    its line of action, on five DOFs (the sun's x, y, the crank's x, y, u), with its
    damper (:func:`mesh_law`).
    """
    kind, law, constant, clearance, compression_only, dofs, n_local = table
    energy = 0.0
    G = work[_G0]
    for e in range(MESH0, MESH0 + N_MESHES):
        g = b[e, 0]
        gdot = bdot[e, 0]
        for m in range(5):
            qm = q[dofs[e, m]]
            g += A[e, 0, m] * qm
            if damping:
                gdot += A[e, 0, m] * v[dofs[e, m]] + Adot[e, 0, m] * qm
        touching, phi, slope, c, elastic = mesh_law(g, gdot, constant[e], m_eq[e], zeta, ramp_depth, damping)
        if not touching:
            continue
        energy += elastic
        for m in range(5):
            F[dofs[e, m]] += phi * A[e, 0, m]
        if want_tangent:
            for m in range(5):
                G[m] = slope * A[e, 0, m]
                if damping:
                    G[m] += c * (c1 * A[e, 0, m] + Adot[e, 0, m])
            for m in range(5):
                dm = dofs[e, m]
                for n in range(5):
                    K[dm, dofs[e, n]] += A[e, 0, m] * G[n]
    return energy


# the Palmgren bearings: crank-carrier, cam-disc-bore, carrier-housing (elements.py)
BEARINGS = np.array(list(range(CRANK_BEARING0, PIN0)) + [CARRIER_BEARING])
# rows of the assembly's work array: the bearings' quantities (_bearings), one per
# bearing, then an element's two tangent rows G (up to 6 local DOFs); the pins' gaps and
# roots use the first two rows first (_pin_contacts)
_DX, _DY, _WX, _WY, _PHI, _NX, _NY, _J00, _J01, _J10, _J11, _C, _ENERGY, _G0 = range(14)
_WORK_ROWS, _WORK_COLUMNS = _G0 + 2, max(BEARINGS.shape[0], 6, N_PIN_CONTACTS)


@kernel()
def element_workspace():
    """The work array of :func:`internal_force`, allocated once per sweep."""
    return np.empty((_WORK_ROWS, _WORK_COLUMNS))


@kernel(fastmath=FAST, inline="always")
def _bearings(q, v, c1, A, b, Adot, bdot, table, m_eq, zeta, ramp_depth, damping, want_tangent, F, K, work):
    """Add the Palmgren bearings (vector elements with a circular dead zone of radius the
    clearance) to F (and K); returns their elastic energy (0 with damping).

    In three passes: the gap vectors d = A q + b and their rates; the force law of every
    bearing (:func:`bearing_law`, branch-free, so that the bearings' square roots and
    Palmgren powers run side by side on SIMD lanes rather than one waiting for the other); and the scatter
    of the generalised forces (and the tangent) to the bearings' DOFs.
    """
    kind, law, constant, clearance, compression_only, dofs, n_local = table
    nb = BEARINGS.shape[0]
    for i in range(nb):
        e = BEARINGS[i]
        dx, dy, wx, wy = _vector_gap(e, n_local[e], q, v, A, b, Adot, bdot, dofs, damping)
        work[_DX, i] = dx
        work[_DY, i] = dy
        work[_WX, i] = wx
        work[_WY, i] = wy
    energy = 0.0
    for i in range(nb):
        e = BEARINGS[i]
        phi, nx, ny, j00, j01, j10, j11, c, elastic = bearing_law(
            work[_DX, i], work[_DY, i], work[_WX, i], work[_WY, i], clearance[e], constant[e], m_eq[e], zeta,
            ramp_depth, damping, law[e] == PALMGREN_PER_AXIS)
        energy += elastic
        work[_ENERGY, i] = elastic
        work[_PHI, i] = phi
        work[_NX, i] = nx
        work[_NY, i] = ny
        if want_tangent:
            work[_J00, i] = j00
            work[_J01, i] = j01
            work[_J10, i] = j10
            work[_J11, i] = j11
            work[_C, i] = c
    # the bearings in series with a linear spring (the crank shafts' bending): their law again,
    # apart, so that the loop above stays the same branch-free loop for every parameter set
    for i in range(nb):
        e = BEARINGS[i]
        if not constant[SERIES0 + e] > 0.0:
            continue
        phi, nx, ny, j00, j01, j10, j11, c, elastic = bearing_series_law(
            work[_DX, i], work[_DY, i], work[_WX, i], work[_WY, i], clearance[e], constant[e],
            constant[SERIES0 + e], m_eq[e], zeta, ramp_depth, damping, law[e] == PALMGREN_PER_AXIS)
        energy += elastic - work[_ENERGY, i]
        work[_PHI, i] = phi
        work[_NX, i] = nx
        work[_NY, i] = ny
        work[_J00, i] = j00
        work[_J01, i] = j01
        work[_J10, i] = j10
        work[_J11, i] = j11
        work[_C, i] = c
    G = work[_G0:_G0 + 2]
    for i in range(nb):
        phi = work[_PHI, i]
        if phi == 0.0:
            continue
        e = BEARINGS[i]
        nl = n_local[e]
        nx, ny = work[_NX, i], work[_NY, i]
        for m in range(nl):
            F[dofs[e, m]] += phi * (A[e, 0, m] * nx + A[e, 1, m] * ny)
        if not want_tangent:
            continue
        j00, j01, j10, j11, c = work[_J00, i], work[_J01, i], work[_J10, i], work[_J11, i], work[_C, i]
        for m in range(nl):
            a0 = A[e, 0, m]
            a1 = A[e, 1, m]
            G[0, m] = j00 * a0 + j01 * a1
            G[1, m] = j10 * a0 + j11 * a1
            if damping:
                proj = c * (nx * (c1 * a0 + Adot[e, 0, m]) + ny * (c1 * a1 + Adot[e, 1, m]))
                G[0, m] += nx * proj
                G[1, m] += ny * proj
        _add_element_tangent(K, dofs, e, A, G, nl)
    return energy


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
_W, _INV, _MCG, _GROUP_COLUMNS = 3, 12, 15, 24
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


@kernel(fastmath=FAST)
def residual(q, v, mass, c0, acc_const, c1, f_ext, A, b, Adot, bdot, pins, pin_rates, table, m_eq, zeta, ramp_depth,
             regularisation, damping, want_tangent, F, K, R, inverse_scale, work):
    """R(q) = M (c0 q + acc_const) + F_int(q, v) - f_ext, with v = v(q) of slope c1
    (the Newmark velocity; 0 in statics), and its tangent in K.

    Returns the scaled residual max-norm (rotational rows divided by a reference
    length: times ``inverse_scale``) and the potential whose gradient R is when there
    is no damping: elastic energy + M (c0 q^2 / 2 + acc_const q) - f_ext q (0 with
    damping, where there is none).  With no mass and no load it is the internal force
    alone, F and K exactly as :func:`internal_force` gives them, and the potential is
    the elastic energy (:meth:`rvmodel.model.ReducerModel.internal` uses it so).

    The assembly, :func:`internal_force`, is a kernel of its own that this one calls:
    numba's inlining of it here took 91-101 s of each big variant's compile, and the
    quasi-static kernels compile in 96 s instead of 307-317 (2026-12-18), for a
    quasi-static step 1-4 % slower and results that differ by rounding at most
    (docs/model.md)."""
    n = q.shape[0]
    potential = internal_force(q, v, c1, A, b, Adot, bdot, pins, pin_rates, table, m_eq, zeta, ramp_depth,
                               regularisation, damping, want_tangent, F, K, work)
    norm = 0.0
    for i in range(n):
        R[i] = F[i] + mass[i] * (c0 * q[i] + acc_const[i]) - f_ext[i]
        if not damping:
            potential += mass[i] * (0.5 * c0 * q[i] + acc_const[i]) * q[i] - f_ext[i] * q[i]
        if want_tangent:
            K[i, i] += mass[i] * c0
        norm = max(norm, abs(R[i]) * inverse_scale[i])
    return norm, potential


@kernel(inline="always")
def _newmark_velocity(q, c1, vel_const, v):
    """v = c1 q + vel_const: the velocity the Newmark update gives displacement q (v = 0 in statics)."""
    for i in range(q.shape[0]):
        v[i] = c1 * q[i] + vel_const[i]


@kernel()
def newton_workspace(n):
    """Work arrays of :func:`newton_solve` for ``n`` DOFs: vectors (9, n), matrices (2, n, n),
    the tangent's factors (:func:`factor_tangent`) and the assembly's (:func:`element_workspace`)."""
    return (np.empty((9, n)), np.empty((2, n, n)), np.empty((4, 3, _GROUP_COLUMNS)),
            np.empty((N_CRANK_DOFS, N_CRANK_DOFS)), element_workspace())


# Newton-chord: the tangent is evaluated again only after a step longer than ``chord_step``
# (m, an argument of newton_solve), or when chord steps contract by less than this per step.
CHORD_CONTRACTION = 0.1


@kernel()
def newton_solve(q, mass, c0, acc_const, c1, vel_const, f_ext, A, b, Adot, bdot, pins, pin_rates, table, m_eq, zeta,
                 ramp_depth, regularisation, damping, length_scale, xtol, ftol, max_iter, chord_step, vectors, matrices,
                 groups, crank_system, element_work):
    """Solve R(q) = 0 in place by a Newton-chord iteration with a backtracking line search.

    Converged when a full step is below ``xtol`` (m; rotations times a reference
    length), when the error estimate theta / (1 - theta) * step (theta the contraction
    of two successive full steps) is, or when the scaled residual is below ``ftol`` (N).

    The first step is Newton's, from the tangent at the start.  After a full step no
    longer than ``chord_step`` (m) the residual is evaluated without its tangent and the
    next step reuses the factors at hand (a chord step), for as long as the steps
    contract by ``CHORD_CONTRACTION`` or better; otherwise the tangent is evaluated
    again.  Close to the solution a chord step costs a residual and a back-substitution
    where a Newton step costs a residual, a tangent and a factorisation.  The converged
    point is the same: the stop tests the step, whichever matrix made it.

    ``vectors``, ``matrices``, ``groups``, ``crank_system``, ``element_work`` are work arrays
    (:func:`newton_workspace`), allocated once per sweep rather than once per step.
    Returns (status, iterations, scaled residual norm); iterations count the steps
    (linear solves), chord steps included.  The norm is that of the last residual
    evaluated: when the stop tests the step, the residual at the start of the last step,
    whose end is not evaluated (the stop needs no residual there).
    """
    n = q.shape[0]
    v, F, R, dq, trial, F_t, R_t, rhs = (vectors[0], vectors[1], vectors[2], vectors[3], vectors[4],
                                         vectors[5], vectors[6], vectors[7])
    K = matrices[0]
    K_t = matrices[1]
    inverse_scale = vectors[8]
    for i in range(n):
        inverse_scale[i] = 1.0 / length_scale[i]
    _newmark_velocity(q, c1, vel_const, v)
    norm, potential = residual(q, v, mass, c0, acc_const, c1, f_ext, A, b, Adot, bdot, pins, pin_rates,
                                table, m_eq, zeta, ramp_depth, regularisation, damping, True, F, K, R, inverse_scale,
                                element_work)
    if not math.isfinite(norm):
        return NEWTON_NOT_FINITE, 0, norm
    fresh = True  # K holds the tangent at q, not yet factored
    factored = False  # groups / crank_system hold the factors of a tangent
    chords = 0  # chord steps taken with the current factors
    previous_step = 0.0
    for iteration in range(1, max_iter + 1):
        if norm <= ftol:
            return NEWTON_CONVERGED, iteration - 1, norm
        for i in range(n):
            rhs[i] = -R[i]
        if fresh:
            factored = factor_tangent(K, groups, crank_system)
            fresh = False
            chords = 0
            if not factored and not solve_dense_inplace(K, rhs, dq):  # K is rebuilt before its next use
                return NEWTON_NOT_FINITE, iteration, norm
        else:
            chords += 1
        if factored:
            solve_factored_tangent(groups, crank_system, rhs, dq)
        step = 0.0
        slope = 0.0  # directional derivative of the potential along dq (< 0: descent)
        for i in range(n):
            step = max(step, abs(dq[i]) * length_scale[i])
            slope += R[i] * dq[i]
        if not math.isfinite(step):
            return NEWTON_NOT_FINITE, iteration, norm
        theta = step / previous_step if previous_step > 0.0 else 1.0
        # The error estimate: with the contraction theta = step / previous full step, the
        # error left after this step is at most theta / (1 - theta) * step.  Below xtol the
        # step is taken without evaluating the residual once more.  A first chord step is
        # never accepted so: its contraction against the Newton step before it says nothing
        # of how far the old tangent is from the new one (near a contact's onset the
        # Palmgren stiffness changes fast); two chord steps with the same factors do.
        trusted = chords != 1
        # A step below xtol is taken without evaluating the residual at its end: the line
        # search would accept it whatever that residual is, and the stop tests the step.
        if step <= xtol or (trusted and previous_step > 0.0 and theta < 0.5
                            and theta / (1.0 - theta) * step <= xtol):
            for i in range(n):
                q[i] += dq[i]
            return NEWTON_CONVERGED, iteration, norm
        want_tangent = step > chord_step or not factored or (previous_step > 0.0 and theta > CHORD_CONTRACTION)
        alpha = 1.0
        accepted = False
        for _ in range(40):
            for i in range(n):
                trial[i] = q[i] + alpha * dq[i]
            _newmark_velocity(trial, c1, vel_const, v)
            norm_t, potential_t = residual(trial, v, mass, c0, acc_const, c1, f_ext, A, b, Adot, bdot,
                                            pins, pin_rates, table, m_eq, zeta, ramp_depth, regularisation, damping,
                                            want_tangent, F_t, K_t, R_t, inverse_scale,
                                            element_work)
            if math.isfinite(norm_t):
                if alpha * step <= xtol or norm_t <= (1.0 - 1e-4 * alpha) * norm:
                    accepted = True
                elif not damping and potential_t <= potential + 1e-4 * alpha * slope:
                    # Without damping R is the gradient of a convex potential: a sufficient
                    # decrease of the potential (Armijo) is progress even where the residual's
                    # max-norm grows, as it does far from equilibrium at contact changes.
                    accepted = True
                if accepted:
                    break
            alpha *= 0.5
            # A step the line search has to shorten is not trusted to the old factors
            # (chord steps damped by a constant factor converge only linearly, and never
            # contract enough to refresh the tangent): the point it accepts brings its tangent.
            want_tangent = True
        if not accepted:
            return NEWTON_LINE_SEARCH_FAILED, iteration, norm
        for i in range(n):
            q[i] = trial[i]
        # the trial point's residual (and tangent) become the current ones
        R, R_t = R_t, R
        F, F_t = F_t, F
        if want_tangent:
            K, K_t = K_t, K
            fresh = True
        norm = norm_t
        potential = potential_t
        previous_step = step if alpha == 1.0 else 0.0
    return NEWTON_MAX_ITER, max_iter, norm
