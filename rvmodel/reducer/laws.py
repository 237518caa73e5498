"""The elements' force laws (SI), written once for every solver and both layouts
(one error set, or several in lockstep): scalar functions of a gap, branch-free
where several run side by side on SIMD lanes.

* linear: f = k g
* Palmgren: f = (C g)^(10/9) for g > 0, the closed form of the source's secant
  law k = C P^0.1; its tangent (10/9) f / g vanishes at first contact.  Its
  powers come from one inverse 18th root, :func:`inverse_root18`, with no
  division and no libm call.

Damping (dynamic solver only): a damper per element, acting while in contact,
c = 2 zeta sqrt(k_t m_eq) s(p / p_ramp), with k_t the tangent stiffness, m_eq
the element's reduced mass and s the smoothstep ramp over the first p_ramp of
penetration.  It acts on the full gap rate.  The total element force is clamped
at >= 0: a damper never pulls two bodies together.

:func:`bearing_law` is a Palmgren bearing with a dead zone (circular, or per axis),
:func:`mesh_law` a linear compression-only mesh, :func:`palmgren_contact` (and
:func:`palmgren_from_root`) a pin contact's Palmgren law with its damper;
:func:`force_law` the elastic laws of the element table, with their first two
derivatives.
"""

from __future__ import annotations

import math

import numpy as np

from rvmodel.numerics.jit import kernel, FAST, high_word, from_high_word
from rvmodel.reducer.elements import LINEAR

__all__ = ["inverse_root18", "root18_guess", "ROOT18_GUESS_ERROR", "power16", "force_law", "palmgren_contact",
           "palmgren_from_root", "series_palmgren", "bearing_law", "bearing_series_law", "mesh_law"]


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
    float64 operations, which run on SIMD lanes without AVX-512 (rvmodel/numerics/jit.py)."""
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
    y16 = power16(inverse_root18(x))
    ninth = x * y16  # x^(1/9)
    return x * ninth, (10.0 / 9.0) * constant * ninth, (10.0 / 81.0) * constant * constant * y16


@kernel(fastmath=FAST, inline="always")
def power16(y):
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
    computes the roots of all its contacts first (:func:`rvmodel.numerics.assembly.pin_contacts`)."""
    x = constant * p
    y16 = power16(y)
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
        ninth = u * power16(inverse_root18(u))
        step = (x + u * ninth / k - p) / (1.0 + (10.0 / 9.0) * constant * ninth / k)
        x = x - step
        if step <= 1e-15 * x:
            break
    u = constant * x
    y16 = power16(inverse_root18(u))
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


@kernel(fastmath=FAST, inline="always")
def bearing_law(dx, dy, wx, wy, clearance, constant, m_eq, zeta, ramp_depth, damping, per_axis):
    """The force of a Palmgren bearing with a dead zone of half-width the clearance, from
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

    In three parts, the dead zone (:func:`_bearing_gap`), the contact law
    (:func:`palmgren_contact`) and the tangent (:func:`_bearing_force`), which
    :func:`bearing_series_law` shares with its own contact law: each law compiles only its
    own contact law (a body chosen by a constant flag had both compiled, numba drops
    neither, rvmodel/numerics/jit.py).
    """
    wx, wy, sx, sy, touching, p, reach, nx, ny = _bearing_gap(dx, dy, wx, wy, clearance, per_axis)
    f, fp, c, dc = palmgren_contact(constant, p, m_eq, zeta, ramp_depth, damping)
    energy = 0.0
    if not damping:
        energy = (9.0 / 19.0) * f * p if touching else 0.0
    return _bearing_force(f, fp, c, dc, energy, wx, wy, sx, sy, touching, reach, nx, ny, damping, per_axis)


@kernel(fastmath=FAST, inline="always")
def bearing_series_law(dx, dy, wx, wy, clearance, constant, series, m_eq, zeta, ramp_depth, damping, per_axis):
    """:func:`bearing_law` for a bearing in series with a linear spring of stiffness
    ``series`` (N/m, along the force; :func:`series_palmgren`)."""
    wx, wy, sx, sy, touching, p, reach, nx, ny = _bearing_gap(dx, dy, wx, wy, clearance, per_axis)
    f, fp, c, dc, elastic = series_palmgren(constant, series, p, m_eq, zeta, ramp_depth, damping)
    energy = 0.0
    if not damping:
        energy = elastic if touching else 0.0
    return _bearing_force(f, fp, c, dc, energy, wx, wy, sx, sy, touching, reach, nx, ny, damping, per_axis)


@kernel(fastmath=FAST, inline="always")
def _bearing_gap(dx, dy, wx, wy, clearance, per_axis):
    """The dead zone of :func:`bearing_law`: the gap's rate w (per axis: D w), the axes
    outside their band sx, sy, whether the bearing touches, its penetration p, the length
    ``reach`` that the normal n = d / reach divides by (per axis: e / reach; 1.0 stand-ins
    where the bearing is free), and n."""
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
    return wx, wy, sx, sy, touching, p, reach, nx, ny


@kernel(fastmath=FAST, inline="always")
def _bearing_force(f, fp, c, dc, energy, wx, wy, sx, sy, touching, reach, nx, ny, damping, per_axis):
    """The force and tangent of :func:`bearing_law` from its contact law's f(p), f'(p), damper
    c(p) and dc/dp and the dead zone's (:func:`_bearing_gap`)."""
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

