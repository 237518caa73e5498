"""The Newton-chord iteration that both solvers use, on one error set: the solve of
R(q) = 0 at an angle (statics) or a time step (dynamics), with a backtracking line
search.  The lockstep variant for LANES sets is :func:`rvmodel.numerics.lanes.newton_solve_lanes`,
which takes the same steps and hands any lane that needs more back to :func:`newton_solve`.
"""

from __future__ import annotations

from collections import namedtuple
import math

import numpy as np

from numba.cpython.unsafe.tuple import tuple_setitem

from rvmodel.numerics.jit import kernel, filled, lane_width, load, put, run_time
from rvmodel.numerics.assembly import residual, element_workspace
from rvmodel.numerics.linalg import (factor_tangent, solve_factored_tangent, solve_dense_inplace, N_CRANK_DOFS, GROUP_COLUMNS)

__all__ = ["newton_solve", "newton_workspace", "NewtonControls", "newton_converged", "wants_fresh_tangent",
           "judge_step", "residual_decreased", "SUFFICIENT_DECREASE",
           "contraction", "newmark_velocity", "newton_rhs", "step_length",
           "CHORD_CONTRACTION", "NEWTON_CONVERGED", "NEWTON_MAX_ITER", "NEWTON_LINE_SEARCH_FAILED",
           "NEWTON_NOT_FINITE"]

NEWTON_CONVERGED, NEWTON_MAX_ITER, NEWTON_LINE_SEARCH_FAILED, NEWTON_NOT_FINITE = 0, 1, 2, 3

NewtonControls = namedtuple("NewtonControls", "xtol ftol max_iter chord_step")
NewtonControls.__doc__ = """The stop and the chord switch of :func:`newton_solve`: step tolerance xtol (m;
rotations times their reference length), residual tolerance ftol (N), max_iter steps, and chord_step (m),
the longest full step after which the next step reuses the factors at hand."""


@kernel(inline="always")
def newmark_velocity(q, c1, vel_const, v):
    """v = c1 q + vel_const: the velocity the Newmark update gives displacement q (v = 0 in
    statics), in every lane (q, vel_const, v (n) or (n, L): :mod:`rvmodel.numerics.jit`)."""
    L = lane_width(q, 1)
    for i in range(q.shape[0]):
        x, w = load(q, i), load(vel_const, i)
        for l in range(L):
            put(v, i, l, c1 * x[l] + w[l])


@kernel(inline="always")
def newton_rhs(R, rhs):
    """rhs = -R, the right-hand side of a Newton step, in every lane."""
    L = lane_width(R, 1)
    for i in range(R.shape[0]):
        x = load(R, i)
        for l in range(L):
            put(rhs, i, l, -x[l])


@kernel(inline="always")
def step_length(dq, length_scale):
    """The length of a step dq in every lane (a tuple of the lanes): max |dq_i| times the
    reference length of DOF i (m), the length the convergence tests compare."""
    L = lane_width(dq, 1)
    step = filled(dq, 1, 0.0)
    for i in range(dq.shape[0]):
        x = load(dq, i)
        for l in range(L):
            step = tuple_setitem(step, l, max(step[l], abs(x[l]) * length_scale[i]))
    return step


@kernel()
def newton_workspace(n):
    """Work arrays of :func:`newton_solve` for ``n`` DOFs: vectors (9, n), matrices (2, n, n),
    the tangent's factors (:func:`factor_tangent`) and the assembly's (:func:`element_workspace`)."""
    return (np.empty((9, n)), np.empty((2, n, n)), np.empty((4, 3, GROUP_COLUMNS)),
            np.empty((N_CRANK_DOFS, N_CRANK_DOFS)), element_workspace())


# Newton-chord: the tangent is evaluated again only after a step longer than ``chord_step``
# (m, an argument of newton_solve), or when chord steps contract by less than this per step.
CHORD_CONTRACTION = 0.1


@kernel(inline="always")
def contraction(step, previous_step):
    """theta = step / previous full step (1 after a step that was not full, or none)."""
    return step / previous_step if previous_step > 0.0 else 1.0


@kernel(inline="always")
def newton_converged(step, previous_step, theta, chords, xtol):
    """The stop of a Newton-chord step of length ``step`` (m, scaled): the step is below xtol,
    or the error estimate is.  With the contraction theta, the error left after this step is
    at most theta / (1 - theta) * step.  A first chord step (``chords`` = 1: the steps taken
    with these factors before this one) is never accepted so: its contraction against the
    Newton step before it says nothing of how far the old tangent is from the new one (near
    a contact's onset the Palmgren stiffness changes fast); two chord steps with the same
    factors do."""
    trusted = chords != 1
    return step <= xtol or (trusted and previous_step > 0.0 and theta < 0.5 and theta / (1.0 - theta) * step <= xtol)


@kernel(inline="always")
def wants_fresh_tangent(step, previous_step, theta, chord_step):
    """Whether the point a step of length ``step`` leads to brings a fresh tangent: after a step
    beyond ``chord_step``, or a contraction worse than CHORD_CONTRACTION."""
    return step > chord_step or (previous_step > 0.0 and theta > CHORD_CONTRACTION)


# Armijo's constant: a trial point is accepted when its residual's norm (in statics, or its
# potential) falls by at least this fraction of what the step's first order promises.
SUFFICIENT_DECREASE = 1e-4


@kernel(inline="always")
def judge_step(step, previous_step, chords, xtol, chord_step):
    """The two decisions on a Newton-chord step of length ``step`` (m, scaled), taken by both
    Newton loops: (converged, fresh_tangent), whether the step ends the iteration
    (:func:`newton_converged`) and whether the point it leads to brings a fresh tangent
    (:func:`wants_fresh_tangent`); ``chords`` as for newton_converged."""
    theta = contraction(step, previous_step)
    return (newton_converged(step, previous_step, theta, chords, xtol),
            wants_fresh_tangent(step, previous_step, theta, chord_step))


@kernel(inline="always")
def residual_decreased(norm_t, norm, alpha):
    """Whether a trial point at ``alpha`` times the step has a residual norm ``norm_t`` that has
    fallen enough from ``norm`` to be accepted (Armijo's test on the norm)."""
    return norm_t <= (1.0 - SUFFICIENT_DECREASE * alpha) * norm


@kernel()
def newton_solve(q, system, newmark, elements, damping, controls, workspace):
    """Solve R(q) = 0 in place by a Newton-chord iteration with a backtracking line search.

    ``system``, ``newmark``, ``elements``: the residual's data (:class:`rvmodel.numerics.assembly.System`,
    :class:`~rvmodel.numerics.assembly.Newmark`, :class:`~rvmodel.numerics.assembly.Elements`); ``damping``:
    whether the dampers act, passed as a literal False (statics) or True (dynamics) where a
    kernel calls, so that numba compiles each case without the other's branches (as a
    field of ``system``, a run-time flag, it made the quasi-static sweep 1.17-1.32x slower);
    ``controls``: :class:`NewtonControls`.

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

    ``workspace`` holds the work arrays (:func:`newton_workspace`), allocated once per sweep
    rather than once per step.
    Returns (status, iterations, scaled residual norm); iterations count the steps
    (linear solves), chord steps included.  The norm is that of the last residual
    evaluated: when the stop tests the step, the residual at the start of the last step,
    whose end is not evaluated (the stop needs no residual there).
    """
    n = q.shape[0]
    length_scale = system.length_scale
    c1, vel_const = newmark.c1, newmark.vel_const
    xtol, ftol, max_iter, chord_step = controls
    vectors, matrices, groups, crank_system, element_work = workspace
    v, F, R, dq, trial, F_t, R_t, rhs = (vectors[0], vectors[1], vectors[2], vectors[3], vectors[4],
                                         vectors[5], vectors[6], vectors[7])
    K = matrices[0]
    K_t = matrices[1]
    inverse_scale = vectors[8]
    for i in range(n):
        inverse_scale[i] = 1.0 / length_scale[i]
    newmark_velocity(q, c1, vel_const, v)
    # the tangent as a run-time True: the residual's variant for a run-time flag (the line
    # search's) serves this call too, where a constant True would compile another variant of
    # the residual and the assembly, the longest kernels to compile
    norm, potential = residual(q, v, system, newmark, elements, damping, run_time(True), F, K, R, inverse_scale,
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
        newton_rhs(R, rhs)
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
        step = step_length(dq, length_scale)[0]
        slope = 0.0  # directional derivative of the potential along dq (< 0: descent)
        for i in range(n):
            slope += R[i] * dq[i]
        if not math.isfinite(step):
            return NEWTON_NOT_FINITE, iteration, norm
        converged, fresh_tangent = judge_step(step, previous_step, chords, xtol, chord_step)
        # A step below xtol is taken without evaluating the residual at its end: the line
        # search would accept it whatever that residual is, and the stop tests the step.
        if converged:
            for i in range(n):
                q[i] += dq[i]
            return NEWTON_CONVERGED, iteration, norm
        want_tangent = not factored or fresh_tangent
        alpha = 1.0
        accepted = False
        for _ in range(40):
            for i in range(n):
                trial[i] = q[i] + alpha * dq[i]
            newmark_velocity(trial, c1, vel_const, v)
            norm_t, potential_t = residual(trial, v, system, newmark, elements, damping, want_tangent, F_t, K_t,
                                           R_t, inverse_scale, element_work)
            if math.isfinite(norm_t):
                if alpha * step <= xtol or residual_decreased(norm_t, norm, alpha):
                    accepted = True
                elif not damping and potential_t <= potential + SUFFICIENT_DECREASE * alpha * slope:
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

