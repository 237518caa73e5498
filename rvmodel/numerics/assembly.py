"""Element forces and their tangent, assembled over the element list: the internal
force and the residual that both solvers' Newton iterations evaluate
(numba-compiled: this is the hot loop).  The force laws are in :mod:`rvmodel.reducer.laws`.

The tangent returned is the exact derivative of the residual (including the
Newmark velocity's dependence on the displacement, dq'/dq = c1), so that
Newton converges quadratically to the tight tolerances finite differences need.

The kernels take the model's data in three named bundles (namedtuples, which
numba passes as structures):

* :class:`System`, what a solve keeps: the diagonal mass, the external load, the
  element table (:meth:`rvmodel.reducer.elements.ElementTable.arrays`), the regularisation
  springs, the reference lengths of the norms, the damping ratio and ramp depth;
* :class:`Elements`, what a time step (or an angle) changes: the gap rows A, their
  offsets b, their rates A', b', the pin contacts' rows and rates
  (:func:`rvmodel.reducer.elements.gather_pin_rows`) and the reduced masses;
* :class:`Newmark`, the time step's Newmark relations: acceleration c0 q + acc_const
  and velocity c1 q + vel_const (all zero in statics, :func:`statics`).
"""

from __future__ import annotations

from collections import namedtuple
import math

import numpy as np

from numba.cpython.unsafe.tuple import tuple_setitem

from rvmodel.numerics.jit import kernel, FAST, columns, filled, lane_width, load, put, unsigned_index
from rvmodel.reducer.laws import bearing_law, bearing_series_law, mesh_law, palmgren_from_root, inverse_root18

from rvmodel.reducer.elements import (SCALAR, PALMGREN_PER_AXIS, SERIES0, DISC_DOF0, N_PINS, N_PIN_CONTACTS, PIN0, CARRIER_BEARING,
                       CRANK_BEARING0, N_DISCS, N_MESHES, MESH0, SUN_SUPPORT)

__all__ = ["System", "Elements", "Newmark", "statics", "internal_force", "residual", "residual_undamped",
           "residual_damped", "reduced_masses", "pin_contacts",
           "add_bearings", "add_sun_support", "add_meshes", "regularisation_forces", "newmark_residual",
           "element_workspace", "BEARINGS", "WORK_ROWS"]

System = namedtuple("System", "mass f_ext table regularisation length_scale zeta ramp_depth")
System.__doc__ = """What a solve keeps: mass (n), f_ext (n), the element table's arrays, regularisation (n),
length_scale (n, m: the reference length of each DOF's norm), zeta and ramp_depth of the dampers.
Whether the dampers act is the kernels' argument ``damping`` of its own, not a field: a
literal False or True where a solver calls, so that numba compiles the Newton loop for
each case with the other's branches removed."""
Elements = namedtuple("Elements", "A b Adot bdot pins pin_rates m_eq")
Elements.__doc__ = """The elements at one angle: gap rows A (N_ELEMENTS, 2, 6) and offsets b, their rates
Adot, bdot, the pin contacts' rows and rates pins, pin_rates (4, 80) and the reduced masses m_eq."""
Newmark = namedtuple("Newmark", "c0 acc_const c1 vel_const")
Newmark.__doc__ = """A time step's Newmark relations: acceleration c0 q + acc_const, velocity c1 q + vel_const."""


def statics(n: int) -> Newmark:
    """The Newmark relations of a static solve: no acceleration, no velocity."""
    zeros = np.zeros(n)
    return Newmark(0.0, zeros, 0.0, zeros)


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
def pin_contacts(j, q, v, c1, pins, offsets, pin_rates, offset_rates, constant, m_eq, zeta, ramp_depth, damping,
                  want_tangent, F, K, first, count, scratch):
    """Add the 40 Palmgren contacts of disc j to F (and K); returns their elastic energy
    (0 with damping, where it is not needed).

    ``pins`` (4, 80): the gap row of every pin contact, n_x, n_y, lever (on the
    disc's x, y, u) in its first three rows; ``offsets`` (80) the gap offsets b (the
    fourth row of pins, or of another error set's: the rows are the same for all);
    ``pin_rates``, ``offset_rates`` their time derivatives.
    ``first``, ``count``: only the disc's pins first, first + 1, ..., first + count - 1
    (counted round the disc, from 0 to 39) are evaluated, the window of
    :func:`rvmodel.numerics.lanes.pin_window`; the others must be free (a gap below 0), where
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
            # time, LLVM loaded the pin arrays element by element (rvmodel/numerics/jit.py)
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


# the Palmgren bearings: crank-carrier, cam-disc-bore, carrier-housing (elements.py)
BEARINGS = np.array(list(range(CRANK_BEARING0, PIN0)) + [CARRIER_BEARING])
# rows of the assembly's work array, whose columns run over (element, lane): the gaps and
# their rates, the laws' inputs and results, one column per bearing or mesh and lane; then
# an element's two tangent rows G of one error set (up to 6 local DOFs; the lockstep has
# its own G, lanes last).  The pins' gaps and roots use the first two rows first (pin_contacts)
(_DX, _DY, _WX, _WY, _PHI, _NX, _NY, _J00, _J01, _J10, _J11, _C, _ENERGY, _CLEARANCE, _CONSTANT, _MASS, _PER_AXIS,
 _G0) = range(18)
#: Rows of the assembly's work array (:func:`element_workspace`; the lockstep's has as many).
WORK_ROWS = _G0 + 2


@kernel()
def element_workspace():
    """The work array of :func:`internal_force`, allocated once per sweep."""
    return np.empty((WORK_ROWS, max(BEARINGS.shape[0], 6, N_PIN_CONTACTS)))


@kernel(fastmath=FAST, inline="always")
def _add_outer(K, dofs, e, A, G, nl):
    """K[d_m, d_k] += sum_r A[e, r, m] G[r, k] over the vector element's nl local DOFs, in every lane."""
    L = lane_width(G, 2)
    for m in range(nl):
        dm = dofs[e, m]
        a0, a1 = A[e, 0, m], A[e, 1, m]
        for k in range(nl):
            dk = dofs[e, k]
            kk, g0, g1 = load(K, (dm, dk)), load(G, (0, k)), load(G, (1, k))
            for l in range(L):
                put(K, (dm, dk), l, kk[l] + (a0 * g0[l] + a1 * g1[l]))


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


@kernel(fastmath=FAST, inline="always")
def _gather_gap(work, c0, e, nl, rows, q, v, elements, dofs, damping):
    """The gap vector d = A q + b of element e (nl local DOFs; ``rows`` = 1: a scalar
    element's d_x only) and, with damping, its rate w = A q' + A' q + b' (0 without), in
    every lane, into columns c0 .. c0 + L of the work rows _DX + r, _WX + r.  Summed in
    registers (a tuple of the lanes) and stored once."""
    A, b, Adot, bdot = elements.A, elements.b, elements.Adot, elements.bdot
    L = lane_width(q, 1)
    for r in range(rows):
        d, w = load(b, (e, r)), load(bdot, (e, r))
        for m in range(nl):
            i = dofs[e, m]
            a, ad = A[e, r, m], Adot[e, r, m]
            x, y = load(q, i), load(v, i)
            for l in range(L):
                d = tuple_setitem(d, l, d[l] + a * x[l])
                if damping:
                    w = tuple_setitem(w, l, w[l] + (a * y[l] + ad * x[l]))
        for l in range(L):
            work[_DX + r, c0 + l] = d[l]
            work[_WX + r, c0 + l] = w[l] if damping else 0.0


@kernel(fastmath=FAST, inline="always")
def _all_free(work, c0, like):
    """Whether the force (row _PHI) of the element at columns c0.. is 0 in every lane: it
    then adds nothing to F or K (its tangent is 0 too), and is skipped."""
    phi = columns(work, _PHI, c0, like)
    free = True
    for l in range(len(like)):
        free = free & (phi[l] == 0.0)
    return free


@kernel(fastmath=FAST, inline="always")
def add_sun_support(q, v, c1, system, elements, damping, want_tangent, F, K, work, G):
    """Add the sun support, a plain linear spring on the sun's x, y (F = k d + c w, always
    engaged), to F (and K) in every lane; returns its elastic energy (0 with damping).

    One body for one error set and for the lockstep (:mod:`rvmodel.numerics.jit`): q, v, F
    (n) or (n, L), K (n, n) or (n, n, L), G (2, >= 2) or (2, 6, L), elements.b, bdot
    (N_ELEMENTS, 2) or (N_ELEMENTS, 2, L); A, Adot, m_eq are common to the lanes."""
    table, zeta = system.table, system.zeta
    kind, law, constant, clearance, compression_only, dofs, n_local = table
    A, Adot, m_eq = elements.A, elements.Adot, elements.m_eq
    e = SUN_SUPPORT
    L = lane_width(q, 1)
    _gather_gap(work, 0, e, 2, 2, q, v, elements, dofs, damping)
    k = constant[e]
    c = 2.0 * zeta * math.sqrt(k * m_eq[e]) if damping else 0.0
    like = load(q, 0)
    dx, dy = columns(work, _DX, 0, like), columns(work, _DY, 0, like)
    wx, wy = columns(work, _WX, 0, like), columns(work, _WY, 0, like)
    energy = 0.0
    for m in range(2):
        i = dofs[e, m]
        f = load(F, i)
        for l in range(L):
            put(F, i, l, f[l] + (A[e, 0, m] * (k * dx[l] + c * wx[l]) + A[e, 1, m] * (k * dy[l] + c * wy[l])))
    if not damping:
        for l in range(L):
            energy += 0.5 * k * (dx[l] * dx[l] + dy[l] * dy[l])
    if want_tangent:
        for r in range(2):
            for m in range(2):
                g = k * A[e, r, m]
                if damping:
                    g += c * (c1 * A[e, r, m] + Adot[e, r, m])
                for l in range(L):
                    put(G, (r, m), l, g)
        _add_outer(K, dofs, e, A, G, 2)
    return energy


@kernel(fastmath=FAST, inline="always")
def add_meshes(q, v, c1, system, elements, damping, want_tangent, F, K, work, G):
    """Add the sun-planet meshes to F (and K) in every lane; returns their elastic energy
    (0 with damping).  Layouts as for :func:`add_sun_support`.

    Each flank (drive and back, elements.py) is a linear, compression-only spring along
    its line of action, on five DOFs (the sun's x, y, the crank's x, y, u), with its
    damper (:func:`mesh_law`).  In three passes, as :func:`add_bearings`: the gaps, the
    law as one loop over (mesh, lane), the scatter (skipped where every lane is open).
    """
    table, zeta, ramp_depth = system.table, system.zeta, system.ramp_depth
    kind, law, constant, clearance, compression_only, dofs, n_local = table
    A, Adot, m_eq = elements.A, elements.Adot, elements.m_eq
    L = lane_width(q, 1)
    like = load(q, 0)
    for i in range(N_MESHES):
        e = MESH0 + i
        _gather_gap(work, i * L, e, 5, 1, q, v, elements, dofs, damping)
        for l in range(L):
            work[_CONSTANT, i * L + l] = constant[e]
            work[_MASS, i * L + l] = m_eq[e]
    energy = 0.0
    for c in range(N_MESHES * L):
        _, phi, slope, damper, elastic = mesh_law(work[_DX, c], work[_WX, c], work[_CONSTANT, c], work[_MASS, c],
                                                  zeta, ramp_depth, damping)
        energy += elastic
        work[_PHI, c] = phi
        work[_NX, c] = slope
        work[_C, c] = damper
    for i in range(N_MESHES):
        c0 = i * L
        if _all_free(work, c0, like):
            continue
        e = MESH0 + i
        phi, slope, c = columns(work, _PHI, c0, like), columns(work, _NX, c0, like), columns(work, _C, c0, like)
        for m in range(5):
            d = dofs[e, m]
            a = A[e, 0, m]
            f = load(F, d)
            for l in range(L):
                put(F, d, l, f[l] + phi[l] * a)
        if want_tangent:
            for m in range(5):
                a = A[e, 0, m]
                r = c1 * a + Adot[e, 0, m]
                for l in range(L):
                    put(G, (0, m), l, slope[l] * a + c[l] * r if damping else slope[l] * a)
            for m in range(5):
                dm = dofs[e, m]
                a = A[e, 0, m]
                for n in range(5):
                    dn = dofs[e, n]
                    kk, gn = load(K, (dm, dn)), load(G, (0, n))
                    for l in range(L):
                        put(K, (dm, dn), l, kk[l] + a * gn[l])
    return energy


@kernel(fastmath=FAST, inline="always")
def _store_bearing_law(work, c, phi, nx, ny, j00, j01, j10, j11, damper, with_tangent):
    """Store a bearing law's results (:func:`bearing_law`) in column c of the work rows: the
    force phi along the unit normal (nx, ny) and, ``with_tangent``, the force's Jacobian j
    and the damper's coefficient."""
    work[_PHI, c] = phi
    work[_NX, c] = nx
    work[_NY, c] = ny
    if with_tangent:
        work[_J00, c] = j00
        work[_J01, c] = j01
        work[_J10, c] = j10
        work[_J11, c] = j11
        work[_C, c] = damper


@kernel(fastmath=FAST, inline="always")
def add_bearings(q, v, c1, system, elements, clearance, damping, want_tangent, F, K, work, G):
    """Add the Palmgren bearings (vector elements with a dead zone of half-width the
    clearance, circular or per axis) to F (and K) in every lane; returns their elastic
    energy (0 with damping).  Layouts as for :func:`add_sun_support`; ``clearance``
    (N_ELEMENTS) or (N_ELEMENTS, L).

    In three passes: the gap vectors d = A q + b and their rates; the force law of every
    bearing (:func:`bearing_law`, branch-free) as one loop over (bearing, lane), so that
    the bearings' square roots and Palmgren powers run side by side on SIMD lanes rather
    than one waiting for the other; and the scatter of the generalised forces (and the
    tangent) to the bearings' DOFs.
    """
    table, zeta, ramp_depth = system.table, system.zeta, system.ramp_depth
    kind, law, constant, _, compression_only, dofs, n_local = table
    A, Adot, m_eq = elements.A, elements.Adot, elements.m_eq
    L = lane_width(q, 1)
    like = load(q, 0)
    nb = BEARINGS.shape[0]
    for i in range(nb):
        e = BEARINGS[i]
        _gather_gap(work, i * L, e, n_local[e], 2, q, v, elements, dofs, damping)
        gap = load(clearance, e)
        per_axis = 1.0 if law[e] == PALMGREN_PER_AXIS else 0.0
        for l in range(L):
            work[_CLEARANCE, i * L + l] = gap[l]
            work[_CONSTANT, i * L + l] = constant[e]
            work[_MASS, i * L + l] = m_eq[e]
            work[_PER_AXIS, i * L + l] = per_axis
    energy = 0.0
    for c in range(nb * L):
        phi, nx, ny, j00, j01, j10, j11, damper, elastic = bearing_law(
            work[_DX, c], work[_DY, c], work[_WX, c], work[_WY, c], work[_CLEARANCE, c], work[_CONSTANT, c],
            work[_MASS, c], zeta, ramp_depth, damping, work[_PER_AXIS, c] > 0.0)
        energy += elastic
        work[_ENERGY, c] = elastic
        # without the tangent, the law's tangent is dropped with its stores
        _store_bearing_law(work, c, phi, nx, ny, j00, j01, j10, j11, damper, want_tangent)
    # the bearings in series with a linear spring (the crank shafts' bending): their law again,
    # apart, so that the loop above stays the same branch-free loop for every parameter set
    for i in range(nb):
        e = BEARINGS[i]
        if not constant[SERIES0 + e] > 0.0:
            continue
        for c in range(i * L, (i + 1) * L):
            phi, nx, ny, j00, j01, j10, j11, damper, elastic = bearing_series_law(
                work[_DX, c], work[_DY, c], work[_WX, c], work[_WY, c], work[_CLEARANCE, c], constant[e],
                constant[SERIES0 + e], work[_MASS, c], zeta, ramp_depth, damping, work[_PER_AXIS, c] > 0.0)
            energy += elastic - work[_ENERGY, c]
            _store_bearing_law(work, c, phi, nx, ny, j00, j01, j10, j11, damper, True)
    for i in range(nb):
        c0 = i * L
        if _all_free(work, c0, like):
            continue
        e = BEARINGS[i]
        nl = n_local[e]
        phi, nx, ny = columns(work, _PHI, c0, like), columns(work, _NX, c0, like), columns(work, _NY, c0, like)
        for m in range(nl):
            d = dofs[e, m]
            a0, a1 = A[e, 0, m], A[e, 1, m]
            f = load(F, d)
            for l in range(L):
                put(F, d, l, f[l] + phi[l] * (a0 * nx[l] + a1 * ny[l]))
        if not want_tangent:
            continue
        j00, j01 = columns(work, _J00, c0, like), columns(work, _J01, c0, like)
        j10, j11 = columns(work, _J10, c0, like), columns(work, _J11, c0, like)
        c = columns(work, _C, c0, like)
        for m in range(nl):
            a0, a1 = A[e, 0, m], A[e, 1, m]
            r0, r1 = c1 * a0 + Adot[e, 0, m], c1 * a1 + Adot[e, 1, m]
            for l in range(L):
                g0 = j00[l] * a0 + j01[l] * a1
                g1 = j10[l] * a0 + j11[l] * a1
                if damping:
                    proj = c[l] * (nx[l] * r0 + ny[l] * r1)
                    g0 += nx[l] * proj
                    g1 += ny[l] * proj
                put(G, (0, m), l, g0)
                put(G, (1, m), l, g1)
        _add_element_tangent(K, dofs, e, A, G, nl)
    return energy


@kernel(fastmath=FAST, inline="always")
def regularisation_forces(q, system, want_tangent, F, K):
    """F = the regularisation springs' force (K their stiffness, the rest zeroed) in every
    lane, the start of the assembly; returns their energy (summed over the lanes)."""
    regularisation = system.regularisation
    L = lane_width(q, 1)
    energy = 0.0
    for i in range(q.shape[0]):
        x = load(q, i)
        for l in range(L):
            put(F, i, l, regularisation[i] * x[l])
            energy += 0.5 * regularisation[i] * x[l] * x[l]
    if want_tangent:
        K[:] = 0.0
        for i in range(q.shape[0]):
            for l in range(L):
                put(K, (i, i), l, regularisation[i])
    return energy


@kernel(fastmath=FAST, inline="always")
def newmark_residual(q, system, newmark, damping, want_tangent, F, K, R, inverse_scale, potential):
    """R = M (c0 q + acc_const) + F - f_ext in every lane, and the mass term in K; returns
    each lane's scaled max-norm of R (a tuple of the lanes) and ``potential`` (the elastic
    energy) plus M (c0 q^2 / 2 + acc_const q) - f_ext q (unchanged with damping, where there is none)."""
    mass, f_ext = system.mass, system.f_ext
    c0, acc_const = newmark.c0, newmark.acc_const
    L = lane_width(q, 1)
    norm = filled(q, 1, 0.0)
    for i in range(q.shape[0]):
        f, x, ac = load(F, i), load(q, i), load(acc_const, i)
        for l in range(L):
            r = f[l] + mass[i] * (c0 * x[l] + ac[l]) - f_ext[i]
            put(R, i, l, r)
            if not damping:
                potential += mass[i] * (0.5 * c0 * x[l] + ac[l]) * x[l] - f_ext[i] * x[l]
            norm = tuple_setitem(norm, l, max(norm[l], abs(r) * inverse_scale[i]))
        if want_tangent:
            kk = load(K, (i, i))
            for l in range(L):
                put(K, (i, i), l, kk[l] + mass[i] * c0)
    return norm, potential


@kernel(fastmath=FAST)
def internal_force(q, v, c1, system, elements, damping, want_tangent, F, K, work):
    """F = sum over elements of the generalised element force (+ regularisation);
    K = dF/dq, with v = v(q) of slope c1 (0 in statics).  Returns the elastic energy
    (regularisation included; damping is not conservative and has none, and with
    damping on the elements' energy is not computed: 0 is returned for it).

    ``system``, ``elements``: :class:`System`, :class:`Elements`.  The pin contacts are
    read from ``pins`` / ``pin_rates`` (see :func:`pin_contacts`), every other element
    from its rows of A, b, Adot, bdot (:func:`add_bearings`, :func:`add_sun_support`,
    :func:`add_meshes`, the bodies the lockstep's residual runs too).
    ``work`` is the assembly's scratch (:func:`element_workspace`), passed in so that a
    residual allocates nothing: a heap array per call cost 6 % of a dynamic step.  The
    pins use its first two rows before the bearings do.
    A kernel of its own, which :func:`residual` calls (inlined, it made numba's inlining
    pass take most of a residual's compile time); from Python, call
    :meth:`rvmodel.reducer.model.ReducerModel.internal`, the solvers' way in through :func:`residual`.
    """
    table, zeta, ramp_depth = system.table, system.zeta, system.ramp_depth
    A, b, Adot, bdot, pins, pin_rates, m_eq = elements
    kind, law, constant, clearance, compression_only, dofs, n_local = table
    energy = regularisation_forces(q, system, want_tangent, F, K)
    pin_constant, pin_m_eq = constant[PIN0:CARRIER_BEARING], m_eq[PIN0:CARRIER_BEARING]
    for j in range(N_DISCS):
        # the loop compiled for each case, with the flags constant: it drops what it does not
        # need.  Constants, not damping passed on: numba then drops the other case's branches
        # inside the loop, and LLVM vectorised it better (a quasi-static solve 0.95x)
        if damping and want_tangent:
            pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth, True, True, F, K, 0, N_PINS, work)
        elif damping:
            pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth, True, False, F, K, 0, N_PINS, work)
        elif want_tangent:
            energy += pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth,
                                    False, True, F, K, 0, N_PINS, work)
        else:
            energy += pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth,
                                    False, False, F, K, 0, N_PINS, work)
    G = work[_G0:_G0 + 2]
    energy += add_bearings(q, v, c1, system, elements, clearance, damping, want_tangent, F, K, work, G)
    energy += add_sun_support(q, v, c1, system, elements, damping, want_tangent, F, K, work, G)
    energy += add_meshes(q, v, c1, system, elements, damping, want_tangent, F, K, work, G)
    return energy


@kernel(fastmath=FAST)
def residual(q, v, system, newmark, elements, damping, want_tangent, F, K, R, inverse_scale, work):
    """R(q) = M (c0 q + acc_const) + F_int(q, v) - f_ext, with v = v(q) of slope c1
    (the Newmark velocity; 0 in statics), and its tangent in K (``newmark``: :class:`Newmark`).

    Returns the scaled residual max-norm (rotational rows divided by a reference
    length: times ``inverse_scale``) and the potential whose gradient R is when there
    is no damping: elastic energy + M (c0 q^2 / 2 + acc_const q) - f_ext q (0 with
    damping, where there is none).  With no mass and no load it is the internal force
    alone, F and K exactly as :func:`internal_force` gives them, and the potential is
    the elastic energy (:meth:`rvmodel.reducer.model.ReducerModel.internal` uses it so).

    The assembly, :func:`internal_force`, is a kernel of its own that this one calls:
    numba's inlining of it here took most of each big variant's compile, for a
    quasi-static step 1-4 % faster at most (docs/model.md)."""
    potential = internal_force(q, v, newmark.c1, system, elements, damping, want_tangent, F, K, work)
    norm, potential = newmark_residual(q, system, newmark, damping, want_tangent, F, K, R, inverse_scale, potential)
    return norm[0], potential


@kernel(fastmath=FAST)
def residual_undamped(q, v, system, newmark, elements, want_tangent, F, K, R, inverse_scale, work):
    """:func:`residual` without damping, for a call from Python: ``damping`` reaches the
    kernels as the literal False of the quasi-static Newton loop, whose compiled variant
    this one shares.  Called from Python with a flag, residual would be compiled once
    more with the flag at run time, both laws' branches in it."""
    return residual(q, v, system, newmark, elements, False, want_tangent, F, K, R, inverse_scale, work)


@kernel(fastmath=FAST)
def residual_damped(q, v, system, newmark, elements, want_tangent, F, K, R, inverse_scale, work):
    """:func:`residual` with damping, for a call from Python (as :func:`residual_undamped`)."""
    return residual(q, v, system, newmark, elements, True, want_tangent, F, K, R, inverse_scale, work)
