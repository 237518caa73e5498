"""The dynamic solver's Newton iteration for LANES error sets at once, on SIMD lanes.

A dynamic time step is small, dense and serial: a 20-DOF residual, a 20 x 20
tangent, a block factorisation, three or four chord iterations.  One error set
at a time, most of that work (the bearings, the meshes, the factorisation and
the back-substitutions, the Newton loop's vector work) is scalar code.  But the
error sets of a tolerance study share everything except their errors, and at
the same time step their gap rows A, A' (hence the reduced masses) are the
same: only the gap offsets b, b', the clearances and the states differ.  So
``LANES`` sets are integrated in lockstep, with every per-DOF quantity laid out
lanes-last, ``x[..., lane]``, and the innermost loop of every kernel here runs
over the lanes, loaded whole before anything is stored (:func:`lanes_of`), which
LLVM's SLP vectoriser packs into SIMD registers, one error set per lane; the
force laws of the bearings and meshes run as one loop over (element, lane).  The
element kernels (the bearings, the sun support, the meshes, the regularisation and
the Newmark rows of the residual) and the factorisation and its solves are the
one-set ones (:mod:`rvmodel.numerics.assembly`, :mod:`rvmodel.numerics.linalg`),
compiled for this layout (:mod:`rvmodel.numerics.jit`); what is this module's own is
the pins' windows and the lockstep Newton iteration.

The pin contacts are the exception: they already run on SIMD lanes across the
80 pins (:func:`rvmodel.numerics.assembly.pin_contacts`), and are evaluated lane by
lane, each disc on its window of pins near contact only (:func:`pin_window`:
about 21-25 of its 40 pins at rated load), fixed at the Newton start of each
time step and exact while the disc stays within WINDOW_DRIFT of that start;
beyond, all 40 are evaluated.

Every lane makes its own decisions, exactly as :func:`rvmodel.numerics.newton.newton_solve`
would on its own: a lane's iterates, and its result, depend on its own data only,
never on the other lanes (a test checks this bit for bit).  Newton's first step
from the tangent at the predictor, chord steps with its factors, and fresh
tangents where newton_solve would take them (evaluated and factored in lockstep,
taken by the lanes that need them) are done here; a lane that needs anything else
(a line search, a pivot too small for the block factorisation, a non-finite
value, more than max_iter steps) leaves the lockstep at that time step and is
solved by :func:`~rvmodel.numerics.newton.newton_solve` from its predictor, alone.

Layouts: q, v, F, R, acc_const, vel_const (n, L); K (n, n, L); b, bdot
(N_ELEMENTS, 2, L), read for the elements other than the pins; pins, pin_rates
(L, 4, 80), whose rows 0-2 are read from pins[0], pin_rates[0] (the same for all
lanes) and row 3 per lane; clearance (N_ELEMENTS, L).  A, Adot, m_eq are the lanes' common ones.
"""

from __future__ import annotations

from collections import namedtuple
import math

import numpy as np

from rvmodel.numerics.jit import kernel, FAST, LANES, lanes_of
from rvmodel.numerics.assembly import (BEARINGS, WORK_ROWS, Elements, Newmark, System, add_bearings, add_meshes,
                                       add_sun_support, newmark_residual, pin_contacts, regularisation_forces)
from rvmodel.numerics.linalg import GROUP_COLUMNS, N_CRANK_DOFS, factor_tangent_lanes, solve_factored_tangent
from rvmodel.numerics.newton import (NEWTON_CONVERGED, judge_step, newmark_velocity, newton_rhs, newton_solve,
                                     residual_decreased, step_length)
from rvmodel.reducer.elements import CARRIER_BEARING, DISC_DOF0, N_DISCS, N_PIN_CONTACTS, N_PINS, PIN0, pin_column

__all__ = ["LANES", "LaneOffsets", "PinWindows", "lanes_workspace", "residual_lanes", "newton_solve_lanes", "pin_window", "pin_windows", "LANE_ACTIVE", "LANE_DONE", "LANE_ALONE", "WINDOW_MARGIN",
           "WINDOW_DRIFT"]

LaneOffsets = namedtuple("LaneOffsets", "b bdot clearance")
LaneOffsets.__doc__ = """Each lane's gap offsets b, bdot (L, N_ELEMENTS, 2) and clearances (L, N_ELEMENTS) in the
one-set layout, for a lane that :func:`newton_solve_lanes` hands to newton_solve."""
PinWindows = namedtuple("PinWindows", "start windows row_bounds")
PinWindows.__doc__ = """The pin windows of a Newton iteration's start (n, L): each disc's first pin and count in
every lane (N_DISCS, 2, L) and the bounds of the discs' gap rows (N_DISCS, 3) (:func:`pin_windows`)."""

#: A lane's state in :func:`newton_solve_lanes`: still iterating in lockstep; converged
#: (or not live); to be solved alone by :func:`~rvmodel.numerics.newton.newton_solve`.
LANE_ACTIVE, LANE_DONE, LANE_ALONE = 0, 1, 2

#: A disc's pin window (:func:`pin_window`) holds the pins whose gap at the Newton
#: start is above -WINDOW_MARGIN (m), in whole blocks of PIN_BLOCK pins (a SIMD
#: vector's worth, so that the loop over the window runs on full vectors).
WINDOW_MARGIN = 2e-7
#: The window stands in for the whole disc while the disc has moved from the start by
#: less than this (m, in the bound of :func:`_disc_drift`): every pin outside it is
#: then still at least WINDOW_MARGIN - WINDOW_DRIFT from contact.
WINDOW_DRIFT = 1e-7
PIN_BLOCK = 4
_BLOCKS = N_PINS // PIN_BLOCK


def _block_windows() -> np.ndarray:
    """For each set of blocks near contact (a bit mask over the disc's blocks), the
    shortest run of blocks round the disc that holds them all: its first pin and its
    number of pins (0, 0 for the empty set)."""
    windows = np.zeros((1 << _BLOCKS, 2), np.int64)
    for mask in range(1, 1 << _BLOCKS):
        near = [(mask >> k) & 1 for k in range(_BLOCKS)]
        # the longest run of free blocks round the disc is what the window leaves out
        free_length, free_start = 0, 0
        for k in range(_BLOCKS):
            length = 0
            while length < _BLOCKS and not near[(k + length) % _BLOCKS]:
                length += 1
            if length > free_length:
                free_length, free_start = length, k
        windows[mask] = ((free_start + free_length) % _BLOCKS) * PIN_BLOCK, (_BLOCKS - free_length) * PIN_BLOCK
    return windows


_WINDOWS = _block_windows()


@kernel()
def lanes_workspace(n):
    """Work arrays of :func:`newton_solve_lanes` for ``n`` DOFs: lane vectors (11, n, L),
    lane matrices (2, n, n, L), two sets of factors (4, 3, 24, L) and (9, 9, L) (the ones
    in use and a fresh tangent's), the elements' work (WORK_ROWS, bearings x L; the pins'
    gaps and roots take its first two rows first), an element's
    tangent rows (2, 6, L), per-lane numbers (4, L) and flags (6, L), vectors (4, n): one
    lane's, for a lane solved alone, and the inverse length scales, and that lane's pin
    rows and rates (2, 4, 80); the discs' pin windows (N_DISCS, 2, L) and the bounds of
    their gap rows (N_DISCS, 3)."""
    return (np.empty((11, n, LANES)), np.empty((2, n, n, LANES)), np.empty((2, 4, 3, GROUP_COLUMNS, LANES)),
            np.empty((2, N_CRANK_DOFS, N_CRANK_DOFS, LANES)),
            np.empty((WORK_ROWS, max(BEARINGS.shape[0] * LANES, N_PIN_CONTACTS))),
            np.empty((2, 6, LANES)), np.empty((4, LANES)), np.empty((6, LANES), np.int64), np.empty((4, n)),
            np.empty((2, 4, N_PIN_CONTACTS)), np.empty((N_DISCS, 2, LANES), np.int64), np.empty((N_DISCS, 3)))


@kernel(fastmath=FAST, inline="always")
def pin_window(j, q, pins, offsets):
    """The window of disc j's pins at q: the first pin (0-39) and the number of pins of
    the shortest run of blocks of PIN_BLOCK pins round the disc that holds every pin
    whose gap at q is above -WINDOW_MARGIN (0, 0 when there is none; the runs are read
    from a table made once, ``_WINDOWS``).  ``pins``, ``offsets`` as for
    :func:`rvmodel.numerics.assembly.pin_contacts`."""
    d0 = DISC_DOF0 + 3 * j
    q0, q1, q2 = q[d0], q[d0 + 1], q[d0 + 2]
    mask = 0  # bit k: block k holds a pin near contact
    for k in range(N_PINS):
        e = pin_column(j, k)
        near = offsets[e] + pins[0, e] * q0 + pins[1, e] * q1 + pins[2, e] * q2 > -WINDOW_MARGIN
        mask |= np.int64(near) << (k // PIN_BLOCK)
    return _WINDOWS[mask, 0], _WINDOWS[mask, 1]


@kernel(fastmath=FAST)
def pin_windows(live, start, pins, windows, row_bounds):
    """Each live lane's window of each disc at ``start`` (n, L) (:func:`pin_window`; all the
    pins in the other lanes) into ``windows`` (N_DISCS, 2, L), and the largest |entry|
    of each disc's gap rows, x, y, u, into ``row_bounds`` (N_DISCS, 3), for
    :func:`_disc_drift`.  ``pins`` (L, 4, 80) as for :func:`residual_lanes`."""
    for j in range(N_DISCS):
        for r in range(3):
            largest = 0.0
            for e in range(N_PINS * j, N_PINS * (j + 1)):
                largest = max(largest, abs(pins[0, r, e]))
            row_bounds[j, r] = largest
        for l in range(LANES):
            first, count = pin_window(j, start[:, l], pins[0], pins[l, 3]) if live[l] else (0, N_PINS)
            windows[j, 0, l] = first
            windows[j, 1, l] = count


@kernel(fastmath=FAST, inline="always")
def _disc_drift(j, l, q, start, row_bounds):
    """A bound on how far any of disc j's pin gaps has moved in lane l between start and
    q: sum over the disc's x, y, u of |q - start| times the largest |gap row| entry."""
    d0 = DISC_DOF0 + 3 * j
    return (abs(q[d0, l] - start[d0, l]) * row_bounds[j, 0] + abs(q[d0 + 1, l] - start[d0 + 1, l]) * row_bounds[j, 1]
            + abs(q[d0 + 2, l] - start[d0 + 2, l]) * row_bounds[j, 2])


@kernel(fastmath=FAST)
def residual_lanes(live, q, v, system, newmark, elements, clearance, window_state, want_tangent, F, K, R, inverse_scale,
                   work, G, norm):
    """The damped residual of :func:`rvmodel.numerics.assembly.residual` (R, and its tangent in K)
    in every lane, and each lane's scaled max-norm into ``norm`` (L).  The pins are
    evaluated only in the ``live`` lanes (L, nonzero: live): the others' R, K and norm are
    left incomplete, to be ignored.  They hold no error set (a batch's padding), or
    need no residual at this point (:func:`newton_solve_lanes`): the pins are a lane's
    own work, where the other elements are computed on all lanes at once.

    ``system``, ``newmark``, ``elements`` as for residual, in the layout of the module
    docstring; ``clearance`` (N_ELEMENTS, L).  A lane evaluates only the pins of each disc's
    window (``window_state``, :class:`PinWindows`: first pin and count, :func:`pin_window` at
    ``start``), as long as the disc has moved from ``start`` by less than WINDOW_DRIFT
    (``row_bounds``: :func:`_disc_drift`); every pin outside the window is then free, and
    adds nothing.  Else all 40."""
    table, zeta, ramp_depth = system.table, system.zeta, system.ramp_depth
    c1 = newmark.c1
    pins, pin_rates, m_eq = elements.pins, elements.pin_rates, elements.m_eq
    start, windows, row_bounds = window_state
    kind, law, constant, _, compression_only, dofs, n_local = table
    regularisation_forces(q, system, want_tangent, F, K)
    pin_constant, pin_m_eq = constant[PIN0:CARRIER_BEARING], m_eq[PIN0:CARRIER_BEARING]
    for l in range(LANES):
        if not live[l]:
            continue
        q_l, v_l, F_l, K_l = q[:, l], v[:, l], F[:, l], K[:, :, l]
        for j in range(N_DISCS):
            first, count = 0, N_PINS
            if _disc_drift(j, l, q, start, row_bounds) < WINDOW_DRIFT:
                first, count = windows[j, 0, l], windows[j, 1, l]
            # want_tangent is a constant of each variant of this kernel (newton_solve_lanes passes
            # True or False): one call, which drops the tangent's sums where it is False
            pin_contacts(j, q_l, v_l, c1, pins[0], pins[l, 3], pin_rates[0], pin_rates[l, 3], pin_constant, pin_m_eq,
                         zeta, ramp_depth, True, want_tangent, F_l, K_l, first, count, work)
    # the other elements: the one-set assembly's bodies, on the lanes
    add_bearings(q, v, c1, system, elements, clearance, True, want_tangent, F, K, work, G)
    add_sun_support(q, v, c1, system, elements, True, want_tangent, F, K, work, G)
    add_meshes(q, v, c1, system, elements, True, want_tangent, F, K, work, G)
    lane_norms, _ = newmark_residual(q, system, newmark, True, want_tangent, F, K, R, inverse_scale, 0.0)
    for l in range(LANES):
        norm[l] = lane_norms[l]


@kernel(fastmath=FAST, inline="always")
def _take_lanes(take, x, y, weight):
    """In the lanes with take = 1, x[:, l] becomes weight * x[:, l] + y[:, l] (weight 1: take
    a step y; 0: copy y); elsewhere it is left as it is."""
    flags = lanes_of(take)
    for i in range(x.shape[0]):
        old, new = lanes_of(x[i]), lanes_of(y[i])
        for l in range(LANES):
            x[i, l] = weight * old[l] + new[l] if flags[l] != 0 else old[l]


@kernel()
def newton_solve_lanes(live, q, system, newmark, elements, clearance, offsets, controls, workspace, scalar_workspace,
                       outcome):
    """Solve R(q) = 0 in place in every live lane (``system``, ``newmark``, ``elements``,
    ``clearance`` as for :func:`residual_lanes`, ``controls`` as for newton_solve); into
    ``outcome`` = (status, iterations, norms, alone), per lane, ``status``, ``iterations`` and
    ``norms`` as :func:`rvmodel.numerics.newton.newton_solve` returns them (dead lanes: 0, 0, 0),
    and ``alone`` whether the lane was solved alone.

    Each lane takes the steps newton_solve would take, with the same tests and constants:
    Newton's step from the tangent at the start, then chord steps with the same factors,
    and a fresh tangent (evaluated and factored in lockstep, taken by the lanes that need
    it) after a step beyond ``chord_step`` or a contraction worse than CHORD_CONTRACTION.
    Every lane evaluates its first residual with the tangent and the others without it
    (a fresh tangent is evaluated apart), so that a lane's numbers never depend on what
    the other lanes need.  A lane
    that needs a line search, or a factorisation by pivoting, is solved instead by
    newton_solve, alone, from its start: ``offsets`` (:class:`LaneOffsets`) are the lanes'
    offsets and clearances in the one-set layout, for that.
    """
    n = q.shape[0]
    status, iterations, norms, alone = outcome
    xtol, ftol, max_iter, chord_step = controls
    length_scale = system.length_scale
    c1, acc_const, vel_const = newmark.c1, newmark.acc_const, newmark.vel_const
    pins, pin_rates = elements.pins, elements.pin_rates
    vectors, matrices, factor_groups, factor_cranks, bearing_work, G, numbers, flags, lane_vectors, lane_pins, \
        windows, row_bounds = workspace
    v, F, R, dq, trial, F_t, R_t, rhs, start, F_k, R_k = (
        vectors[0], vectors[1], vectors[2], vectors[3], vectors[4], vectors[5], vectors[6], vectors[7], vectors[8],
        vectors[9], vectors[10])
    K, K_t = matrices[0], matrices[1]
    groups, crank_system, fresh_groups, fresh_cranks = factor_groups[0], factor_cranks[0], factor_groups[1], \
        factor_cranks[1]
    norm, norm_t, step, previous_step = numbers[0], numbers[1], numbers[2], numbers[3]
    state, ok, take, chords, refresh, needed = flags[0], flags[1], flags[2], flags[3], flags[4], flags[5]
    q_l, acc_l, vel_l, inverse_scale = lane_vectors[0], lane_vectors[1], lane_vectors[2], lane_vectors[3]
    for i in range(n):
        inverse_scale[i] = 1.0 / length_scale[i]
    for l in range(LANES):
        state[l] = LANE_ACTIVE if live[l] else LANE_DONE
        needed[l] = 1 if live[l] else 0
        status[l] = NEWTON_CONVERGED
        iterations[l] = 0
        norms[l] = 0.0
        previous_step[l] = 0.0
        chords[l] = 0
    for i in range(n):
        x = lanes_of(q[i])
        for l in range(LANES):
            start[i, l] = x[l]
    newmark_velocity(q, c1, vel_const, v)
    pin_windows(live, start, pins, windows, row_bounds)
    at_start = PinWindows(start, windows, row_bounds)
    residual_lanes(needed, q, v, system, newmark, elements, clearance, at_start, True, F, K, R, inverse_scale,
                   bearing_work, G, norm)
    factor_tangent_lanes(K, groups, crank_system, ok)
    for l in range(LANES):
        if state[l] == LANE_ACTIVE and not (math.isfinite(norm[l]) and ok[l] != 0):
            state[l] = LANE_ALONE
    for iteration in range(1, max_iter + 1):
        for l in range(LANES):
            if state[l] == LANE_ACTIVE and norm[l] <= ftol:
                state[l] = LANE_DONE
                iterations[l] = iteration - 1
                norms[l] = norm[l]
        newton_rhs(R, rhs)
        solve_factored_tangent(groups, crank_system, rhs, dq)
        lengths = step_length(dq, length_scale)
        for l in range(LANES):
            step[l] = lengths[l]
        any_active = False
        any_refresh = False
        for l in range(LANES):
            take[l] = 0
            refresh[l] = 0
            if state[l] != LANE_ACTIVE:
                continue
            s = step[l]
            if not math.isfinite(s):
                state[l] = LANE_ALONE
                continue
            converged, fresh_tangent = judge_step(s, previous_step[l], chords[l], xtol, chord_step)
            if converged:
                take[l] = 1
                state[l] = LANE_DONE
                iterations[l] = iteration
                norms[l] = norm[l]
            else:
                any_active = True
                # newton_solve evaluates the tangent again at the end of this step
                if fresh_tangent:
                    refresh[l] = 1
                    any_refresh = True
        _take_lanes(take, q, dq, 1.0)
        if not any_active:
            break
        moving = lanes_of(state)
        for l in range(LANES):
            needed[l] = 1 if moving[l] == LANE_ACTIVE else 0  # the lanes done need no trial residual
        for i in range(n):
            x, d = lanes_of(q[i]), lanes_of(dq[i])
            for l in range(LANES):
                trial[i, l] = x[l] + (d[l] if moving[l] == LANE_ACTIVE else 0.0)
        newmark_velocity(trial, c1, vel_const, v)
        residual_lanes(needed, trial, v, system, newmark, elements, clearance, at_start, False, F_t, K_t, R_t,
                       inverse_scale, bearing_work, G, norm_t)
        for l in range(LANES):
            take[l] = 0
            if state[l] != LANE_ACTIVE:
                refresh[l] = 0
                continue
            # newton_solve's line search accepts the full step on this test (damped: no potential)
            if math.isfinite(norm_t[l]) and residual_decreased(norm_t[l], norm[l], 1.0):
                take[l] = 1
                norm[l] = norm_t[l]
                previous_step[l] = step[l]
                chords[l] += 1
            else:
                state[l] = LANE_ALONE
                refresh[l] = 0
        _take_lanes(take, q, trial, 0.0)
        _take_lanes(take, R, R_t, 0.0)
        if any_refresh:
            residual_lanes(refresh, q, v, system, newmark, elements, clearance, at_start, True, F_k, K_t, R_k,
                           inverse_scale, bearing_work, G, norm_t)
            factor_tangent_lanes(K_t, fresh_groups, fresh_cranks, ok)
            _take_lanes(refresh, groups.reshape((-1, LANES)), fresh_groups.reshape((-1, LANES)), 0.0)
            _take_lanes(refresh, crank_system.reshape((-1, LANES)), fresh_cranks.reshape((-1, LANES)), 0.0)
            for l in range(LANES):
                if refresh[l] != 0:
                    chords[l] = 0
                    if ok[l] == 0:
                        state[l] = LANE_ALONE
    for l in range(LANES):
        if state[l] == LANE_ACTIVE:
            state[l] = LANE_ALONE  # max_iter steps: newton_solve decides
    kind, law, constant, _, compression_only, dofs, n_local = system.table
    for l in range(LANES):
        alone[l] = state[l] == LANE_ALONE
        if state[l] != LANE_ALONE:
            continue
        for i in range(n):
            q_l[i] = start[i, l]
            acc_l[i] = acc_const[i, l]
            vel_l[i] = vel_const[i, l]
        # the lanes share the pin rows (in pins[0]); each has its own offsets (row 3)
        lane_pins[0, :3] = pins[0, :3]
        lane_pins[1, :3] = pin_rates[0, :3]
        lane_pins[0, 3] = pins[l, 3]
        lane_pins[1, 3] = pin_rates[l, 3]
        lane_table = (kind, law, constant, offsets.clearance[l], compression_only, dofs, n_local)
        st, it, res = newton_solve(
            q_l, System(system.mass, system.f_ext, lane_table, system.regularisation, length_scale, system.zeta,
                        system.ramp_depth),
            Newmark(newmark.c0, acc_l, c1, vel_l),
            Elements(elements.A, offsets.b[l], elements.Adot, offsets.bdot[l], lane_pins[0], lane_pins[1],
                     elements.m_eq),
            True, controls, scalar_workspace)
        for i in range(n):
            q[i, l] = q_l[i]
        status[l] = st
        iterations[l] = it
        norms[l] = res
