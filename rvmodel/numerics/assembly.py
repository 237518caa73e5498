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

from rvmodel.numerics.jit import kernel, FAST, unsigned_index
from rvmodel.reducer.laws import bearing_law, bearing_series_law, mesh_law, palmgren_from_root, inverse_root18

from rvmodel.reducer.elements import (SCALAR, PALMGREN_PER_AXIS, SERIES0, DISC_DOF0, N_PINS, N_PIN_CONTACTS, PIN0, CARRIER_BEARING,
                       CRANK_BEARING0, N_DISCS, N_MESHES, MESH0, SUN_SUPPORT)

__all__ = ["System", "Elements", "Newmark", "statics", "internal_force", "residual", "reduced_masses", "pin_contacts",
           "element_workspace", "BEARINGS"]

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
def internal_force(q, v, c1, system, elements, damping, want_tangent, F, K, work):
    """F = sum over elements of the generalised element force (+ regularisation);
    K = dF/dq, with v = v(q) of slope c1 (0 in statics).  Returns the elastic energy
    (regularisation included; damping is not conservative and has none, and with
    damping on the elements' energy is not computed: 0 is returned for it).

    ``system``, ``elements``: :class:`System`, :class:`Elements`.  The pin contacts are
    read from ``pins`` / ``pin_rates`` (see :func:`pin_contacts`), every other element
    from its rows of A, b, Adot, bdot.  The kernels take the element groups
    in the order elements.py lays them out (sun support and meshes, bearings, pins).
    ``work`` is the assembly's scratch (:func:`element_workspace`), passed in so that a
    residual allocates nothing: a heap array per call cost 6 % of a dynamic step.  The
    pins use its first two rows before the bearings do.
    A kernel of its own, which :func:`residual` calls (inlined, it made numba's inlining
    pass take most of a residual's compile time); from Python, call
    :meth:`rvmodel.reducer.model.ReducerModel.internal`, the solvers' way in through :func:`residual`.
    """
    table, regularisation, zeta, ramp_depth = system.table, system.regularisation, system.zeta, system.ramp_depth
    A, b, Adot, bdot, pins, pin_rates, m_eq = elements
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
            pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth, True, True, F, K, 0, N_PINS, work)
        elif damping:
            pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth, True, False, F, K, 0, N_PINS, work)
        elif want_tangent:
            energy += pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth,
                                    False, True, F, K, 0, N_PINS, work)
        else:
            energy += pin_contacts(j, q, v, c1, pins, pins[3], pin_rates, pin_rates[3], pin_constant, pin_m_eq, zeta, ramp_depth,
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
# roots use the first two rows first (pin_contacts)
_DX, _DY, _WX, _WY, _PHI, _NX, _NY, _J00, _J01, _J10, _J11, _C, _ENERGY, _G0 = range(14)
_WORK_ROWS, _WORK_COLUMNS = _G0 + 2, max(BEARINGS.shape[0], 6, N_PIN_CONTACTS)


@kernel()
def element_workspace():
    """The work array of :func:`internal_force`, allocated once per sweep."""
    return np.empty((_WORK_ROWS, _WORK_COLUMNS))


@kernel(fastmath=FAST, inline="always")
def _bearings(q, v, c1, A, b, Adot, bdot, table, m_eq, zeta, ramp_depth, damping, want_tangent, F, K, work):
    """Add the Palmgren bearings (vector elements with a dead zone of half-width the
    clearance, circular or per axis) to F (and K); returns their elastic energy (0 with damping).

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
    numba's inlining of it here took 91-101 s of each big variant's compile, and the
    quasi-static kernels compile in 96 s instead of 307-317 (2026-12-18), for a
    quasi-static step 1-4 % slower and results that differ by rounding at most
    (docs/model.md)."""
    n = q.shape[0]
    mass, f_ext = system.mass, system.f_ext
    c0, acc_const = newmark.c0, newmark.acc_const
    potential = internal_force(q, v, newmark.c1, system, elements, damping, want_tangent, F, K, work)
    norm = 0.0
    for i in range(n):
        R[i] = F[i] + mass[i] * (c0 * q[i] + acc_const[i]) - f_ext[i]
        if not damping:
            potential += mass[i] * (0.5 * c0 * q[i] + acc_const[i]) * q[i] - f_ext[i] * q[i]
        if want_tangent:
            K[i, i] += mass[i] * c0
        norm = max(norm, abs(R[i]) * inverse_scale[i])
    return norm, potential

