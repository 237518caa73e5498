"""Dynamic solver: implicit Newmark-beta with Newton iterations and a line search.

Equations of motion (D'Alembert, fixed-frame DOFs, diagonal M):
M q'' + F_damp + F_int(q, t) = F_ext - M a_nom(t).

Plain average acceleration (gamma = 1/2, beta = 1/4) has been seen to diverge
with compression-only contacts, so numerical damping is on by default:
gamma = 1/2 + a, beta = (1 + a)^2 / 4 with a = ``numerical_damping`` = 0.05,
which damps the highest modes and is second-order accurate at a = 0 only.

The run starts from the quasi-static state at the first angle (including the
inertial load, with the velocity of the quasi-static motion), runs in over
``run_in_revolutions`` of the output, then records one output revolution on
the same angles as :func:`~rvmodel.solvers.quasistatic.solve_quasistatic`.
Each time step's Newton iteration starts from the parabola through the last
three displacements (``predictor``, :data:`PREDICTORS`), which reaches the
same solution in fewer iterations than the Newmark predictor does: far fewer
steps need a fresh tangent (docs/model.md).

Refinement.  With clearances, a crank can carry no load over part of the
revolution; its sun-planet mesh (compression-only, about 7 kHz against the
crank's inertia, omega dt of about 10 at 400 steps per crank revolution) opens
and closes, and the impacts are not resolved.  Two things can follow:

* the rattle grows until the whole mechanism runs away.  The sweep stops a run
  as soon as any deviation from the theoretical motion exceeds
  ``DEVIATION_LIMIT``, far beyond any physical deviation;
* the rattle stays bounded but jolts the discs, and TE(t) carries one-step
  spikes of up to tens of arcsec.  The resolution check finds them: a
  one-step spike of height H has a fourth difference of 6 H over consecutive
  time steps, a TE the step resolves a small one (:func:`te_spike`).

A run that fails (run-away or Newton failure) or whose spikes may exceed
``resolution_tolerance_arcsec`` is integrated again with the time step halved,
and the finer run is accepted when halving changed TE(t) by no more than the
tolerance at any recorded angle; else the halving goes on, up to
``max_refinements`` times.  Every run is recorded on the requested grid, and
the result's options say which time step it took and why.

Lockstep.  Every integration runs ``LANES`` error sets at once, one per SIMD
lane (:mod:`rvmodel.numerics.lanes`; :func:`solve_dynamic_batch` groups the models, and
a single model is a batch with idle lanes).  Each set still takes its own
Newton steps, time steps and refinements, and its result does not depend on
the sets beside it; ``options["steps_solved_alone"]`` counts the time steps at
which it needed a step the lockstep does not take (a line search) and was
solved on its own.
"""

from __future__ import annotations

import math

import numpy as np

from rvmodel.numerics.jit import kernel, slp_vectorization, LANES, lanes_of
from rvmodel.numerics.cache import ensure_kernels_cached

from rvmodel.numerics.assembly import Elements, Newmark, System, reduced_masses
from rvmodel.numerics.newton import NewtonControls, newton_workspace
from rvmodel.reducer.elements import (CARRIER_BEARING, CARRIER_DOFS, N_DOF, N_ELEMENTS, N_PIN_CONTACTS, PIN0,
                        element_geometry_and_rates, element_geometry_lanes, nominal_acceleration,
                        scatter_pin_rows)
from rvmodel.numerics.lanes import LaneOffsets, lanes_workspace, newton_solve_lanes
from rvmodel.reducer.model import ReducerModel
from rvmodel.solvers.quasistatic import output_angles, static_equilibrium
from rvmodel.metrics import ARCSEC_PER_RAD
from rvmodel.solvers.result import SolverResult, ConvergenceError, MOTION_UNSTABLE, RESOLUTION_UNCONVERGED

__all__ = ["solve_dynamic", "solve_dynamic_batch", "DEFAULT_DYNAMIC_STEPS", "PREDICTORS", "newmark_coefficients", "te_spike",
           "check_dynamic_options"]

DEFAULT_DYNAMIC_STEPS = 400  # per crank revolution: ~10 per pin-passing period
# Newton-chord switch (m; newton_solve): the predictor lands within a few 1e-8 m,
# close enough for chord steps from the first tangent to contract fast
DYNAMIC_CHORD_STEP = 1e-7
# m (rotations times the reference length): physical deviations are tens of um (errors,
# clearances, the wind-up: ~25 um at rated load); a larger one is a run-away integration
DEVIATION_LIMIT = 5e-3
OUTPUT_ROTATION = CARRIER_DOFS[2]  # the DOF whose deviation is TE
DEFAULT_RESOLUTION_TOLERANCE = 0.5  # arcsec of TE; see the module docstring
SPIKE_FACTOR = 6.0  # a one-step spike of height H has a fourth difference of 6 H
#: Where a time step's Newton iteration starts (``predictor``; docs/model.md):
#: "extrapolation", the parabola through the last three displacements,
#: 3 q_n - 3 q_n-1 + q_n-2 (the Newmark predictor for the first two steps), or
#: "newmark", q_n + dt v_n + dt^2 / 2 a_n.  The solution is the same to the Newton
#: tolerance; from the parabola it takes fewer iterations.
PREDICTORS = ("extrapolation", "newmark")


def newmark_coefficients(numerical_damping: float) -> tuple[float, float]:
    """(gamma, beta) = (1/2 + a, (1 + a)^2 / 4)."""
    check_dynamic_options(numerical_damping=numerical_damping)
    return 0.5 + numerical_damping, (1.0 + numerical_damping) ** 2 / 4.0


@kernel(inline="always")
def _newmark_predictor(alive, q, v, a, a_nom, c0, c1, dt, gamma, beta, q_prev, acc_const, vel_const):
    """The Newmark predictor of one time step in every ``alive`` lane (:mod:`rvmodel.numerics.lanes`
    layout, (n, L)): q moves to q + dt v + dt^2 / 2 a, and the constants of the step's
    acceleration (c0 q + acc_const) and velocity (c1 q + vel_const) are set; the old q is
    kept in q_prev."""
    go = lanes_of(alive)
    for i in range(q.shape[0]):
        x, w, y = lanes_of(q[i]), lanes_of(v[i]), lanes_of(a[i])
        for l in range(LANES):
            q_prev[i, l] = x[l]
            acc_const[i, l] = -c0 * x[l] - c0 * dt * w[l] - (0.5 / beta - 1.0) * y[l] + a_nom[i]
            vel_const[i, l] = -c1 * x[l] + (1.0 - gamma / beta) * w[l] + dt * (1.0 - 0.5 * gamma / beta) * y[l]
            q[i, l] = x[l] + dt * w[l] + 0.5 * dt * dt * y[l] if go[l] else x[l]


@kernel(inline="always")
def _extrapolated_start(alive, q, q_prev, q_back1, q_back2):
    """Start the Newton iteration of a time step from the parabola through the last three
    displacements in every ``alive`` lane: q = 3 q_n - 3 q_n-1 + q_n-2, with q_n in
    q_prev, q_n-1 in q_back1, q_n-2 in q_back2."""
    go = lanes_of(alive)
    for i in range(q.shape[0]):
        x, y, z, w = lanes_of(q_prev[i]), lanes_of(q_back1[i]), lanes_of(q_back2[i]), lanes_of(q[i])
        for l in range(LANES):
            q[i, l] = 3.0 * (x[l] - y[l]) + z[l] if go[l] else w[l]


@kernel(inline="always")
def _newmark_update(alive, q, q_prev, v, a, c0, dt, gamma, beta, length_scale, deviation):
    """The velocity and acceleration at the end of a time step that moved q_prev to q, in
    every ``alive`` lane, and each lane's largest deviation from the theoretical motion
    (m, rotations scaled) into ``deviation``."""
    go = lanes_of(alive)
    for l in range(LANES):
        deviation[l] = 0.0
    for i in range(q.shape[0]):
        x, x0, w, y, largest = (lanes_of(q[i]), lanes_of(q_prev[i]), lanes_of(v[i]), lanes_of(a[i]),
                                lanes_of(deviation))
        for l in range(LANES):
            a_new = c0 * (x[l] - x0[l]) - c0 * dt * w[l] - (0.5 / beta - 1.0) * y[l]
            v[i, l] = w[l] + dt * ((1.0 - gamma) * y[l] + gamma * a_new) if go[l] else w[l]
            a[i, l] = a_new if go[l] else y[l]
            deviation[l] = max(largest[l], abs(x[l]) * length_scale[i])


@kernel()
def _newmark_sweep(live, theta0, dtheta, n_steps, record_offset, record_every, q0, v0, a0, omega, gamma, beta,
                   extrapolate, geo,
                   planet_directions, disc_directions, pin_directions, err_vectors, err_pins, profile,
                   profile_orders, system, lane_clearance, controls, q_out, iterations, residuals, te_steps, failed):
    """Integrate the ``live`` lanes of a batch (:mod:`rvmodel.numerics.lanes`) in lockstep.

    q0, v0, a0 (n, L): the start of every lane; err_vectors, err_pins, profile,
    profile_orders, lane_clearance: the lanes' errors, one per lane on the first axis.
    Records into q_out (a tuple of L arrays (records, n), one per lane, so that each
    lane's result owns its own), iterations, residuals (L, records) and te_steps (L,
    time steps); ``failed`` (4, L) gets a failed lane's time step (-1: none), Newton
    status and residual, and how many of its time steps it was solved alone (outside
    the lockstep).  A lane that fails stops (its state is frozen, its pins no longer
    evaluated); the others go on."""
    mass = system.mass
    kind, _, _, _, _, dofs, n_local = system.table
    n_el = kind.shape[0]
    n = q0.shape[0]
    A = np.empty((n_el, 2, 6))
    Adot = np.empty((n_el, 2, 6))
    lane_b = np.zeros((LANES, n_el, 2))
    lane_bdot = np.zeros((LANES, n_el, 2))
    b = np.zeros((n_el, 2, LANES))
    bdot = np.zeros((n_el, 2, LANES))
    pins = np.zeros((LANES, 4, N_PIN_CONTACTS))
    pin_rates = np.zeros((LANES, 4, N_PIN_CONTACTS))
    m_eq = np.empty(n_el)
    inverse_mass = 1.0 / mass
    a_nom = np.empty(n)
    acc_const = np.zeros((n, LANES))
    vel_const = np.zeros((n, LANES))
    q = q0.copy()
    v = v0.copy()
    a = a0.copy()
    q_prev = np.empty((n, LANES))
    q_back1 = np.zeros((n, LANES))  # the displacements of the two time steps before q_prev's
    q_back2 = np.zeros((n, LANES))
    deviation = np.zeros(LANES)
    alive = live.copy()
    clearance = np.ascontiguousarray(lane_clearance.T)
    workspace = lanes_workspace(n)
    scalar_workspace = newton_workspace(n)
    status = np.zeros(LANES, np.int64)
    iters = np.zeros(LANES, np.int64)
    res = np.zeros(LANES)
    alone = np.zeros(LANES, np.bool_)
    most_iterations = np.zeros(LANES, np.int64)
    worst_residual = np.zeros(LANES)
    for l in range(LANES):
        failed[0, l] = -1.0
        failed[1, l] = 0.0
        failed[2, l] = 0.0
        failed[3, l] = 0.0
    dt = dtheta / omega
    c0 = 1.0 / (beta * dt * dt)
    c1 = gamma / (beta * dt)
    newmark = Newmark(c0, acc_const, c1, vel_const)
    elements = Elements(A, b, Adot, bdot, pins, pin_rates, m_eq)
    offsets = LaneOffsets(lane_b, lane_bdot, lane_clearance)
    outcome = (status, iters, res, alone)
    for step in range(1, n_steps + 1):
        theta = theta0 + step * dtheta
        if not alive.any():
            break  # every lane has failed
        element_geometry_lanes(theta, omega, geo, planet_directions, disc_directions, pin_directions, err_vectors,
                               err_pins, profile, profile_orders, A, lane_b, pins, Adot, lane_bdot, pin_rates)
        for e in range(n_el):
            if PIN0 <= e < CARRIER_BEARING:
                continue
            for r in range(2):
                for l in range(LANES):
                    b[e, r, l] = lane_b[l, e, r]
                    bdot[e, r, l] = lane_bdot[l, e, r]
        # the gap rows are the same in every lane: so are the reduced masses
        reduced_masses(A, pins[0], kind, dofs, n_local, inverse_mass, m_eq)
        nominal_acceleration(theta, geo, planet_directions, disc_directions, omega, a_nom)
        _newmark_predictor(alive, q, v, a, a_nom, c0, c1, dt, gamma, beta, q_prev, acc_const, vel_const)
        if extrapolate and step >= 3:
            _extrapolated_start(alive, q, q_prev, q_back1, q_back2)
        newton_solve_lanes(alive, q, system, newmark, elements, clearance, offsets, controls, workspace,
                           scalar_workspace, outcome)
        for l in range(LANES):
            if alive[l] and status[l] != 0:
                alive[l] = False
                failed[0, l] = step
                failed[1, l] = status[l]
                failed[2, l] = res[l]
                for i in range(n):
                    q[i, l] = q_prev[i, l]
        _newmark_update(alive, q, q_prev, v, a, c0, dt, gamma, beta, system.length_scale, deviation)
        for i in range(n):
            for l in range(LANES):
                q_back2[i, l] = q_back1[i, l]
                q_back1[i, l] = q_prev[i, l]
        for l in range(LANES):
            if not alive[l]:
                continue
            if deviation[l] > DEVIATION_LIMIT:
                alive[l] = False
                failed[0, l] = step
                failed[1, l] = MOTION_UNSTABLE
                failed[2, l] = deviation[l]
                continue
            failed[3, l] += alone[l]
            most_iterations[l] = max(most_iterations[l], iters[l])
            worst_residual[l] = max(worst_residual[l], res[l])
            if step >= record_offset:
                te_steps[l, step - record_offset] = q[OUTPUT_ROTATION, l]
            if step >= record_offset and (step - record_offset) % record_every == 0:
                k = (step - record_offset) // record_every
                for i in range(n):
                    q_out[l][k, i] = q[i, l]
                iterations[l, k] = most_iterations[l]  # the most over the substeps since the last record
                residuals[l, k] = worst_residual[l]
                most_iterations[l] = 0
                worst_residual[l] = 0.0


def _quasistatic_start(model: ReducerModel, theta: float, dtheta: float, xtol, ftol, max_iter):
    """Quasi-static state with the inertial load, its velocity along the motion, and
    the acceleration the equations of motion give there."""
    omega = model.carrier_speed

    def loaded(angle, guess):
        f_ext = model.load - model.mass * model.nominal_acceleration(angle)
        return static_equilibrium(model, angle, f_ext=f_ext, q_guess=guess, xtol=xtol, ftol=ftol,
                                  max_iter=max_iter)[0]

    q0 = loaded(theta, None)
    v0 = (loaded(theta + dtheta, q0) - loaded(theta - dtheta, q0)) / (2 * dtheta) * omega
    A = np.empty((N_ELEMENTS, 2, 6))
    b = np.empty((N_ELEMENTS, 2))
    Adot, bdot = np.empty_like(A), np.empty_like(b)
    pins, pin_rates = np.empty((4, N_PIN_CONTACTS)), np.empty((4, N_PIN_CONTACTS))
    # the lockstep's geometry kernel for one set: compiled here first, in the sweep's way
    with slp_vectorization():
        element_geometry_and_rates(theta, omega, model.geo, model.planet_directions, model.disc_directions,
                                   model.pin_directions, model.err_vectors, model.err_pins, model.profile,
                                   model.profile_orders, A, b, pins, Adot, bdot, pin_rates)
    scatter_pin_rows(pins, A, b)
    scatter_pin_rows(pin_rates, Adot, bdot)
    F = np.empty(N_DOF)
    K = np.empty((N_DOF, N_DOF))
    model.internal(q0, v0, 0.0, A, b, Adot, bdot, model.reduced_masses(A), True, F, K, want_tangent=False)
    a0 = (model.load - F) / model.mass - model.nominal_acceleration(theta)
    return q0, v0, a0


def solve_dynamic(model: ReducerModel, *, steps_per_crank_rev: int = DEFAULT_DYNAMIC_STEPS,
                  numerical_damping: float = 0.05, run_in_revolutions: float = 0.125,
                  xtol: float = 1e-14, ftol: float = 1e-8, max_iter: int = 60,
                  max_refinements: int = 5, min_refinements: int = 0,
                  resolution_tolerance_arcsec: float | None = DEFAULT_RESOLUTION_TOLERANCE,
                  predictor: str = "extrapolation") -> SolverResult:
    """Dynamic TE over one steady-state output revolution (Newmark-beta).

    Parameters
    ----------
    model : the reducer model, with its operating speed
    steps_per_crank_rev : time steps per crank revolution (the recorded grid is the
        quasi-static solver's at the same value)
    numerical_damping : a of gamma = 1/2 + a, beta = (1 + a)^2 / 4 (0 = average acceleration)
    run_in_revolutions : output revolutions integrated before recording
    xtol, ftol, max_iter : Newton tolerances, as for the quasi-static solver
    max_refinements : how many times the time step may be halved: after a failed
        integration (a Newton failure, or a deviation beyond ``DEVIATION_LIMIT``), or
        when the resolution check asks for it
    min_refinements : how many times the time step is halved before the first
        integration (the recorded grid stays the requested one); with
        ``max_refinements`` equal to it and the check off, a run takes exactly that
        time step, as the points of a finite-difference stencil must
    resolution_tolerance_arcsec : the resolution check (module docstring).  A run whose
        TE(t) shows a one-step spike that may exceed this (a fourth difference over
        consecutive time steps beyond ``SPIKE_FACTOR`` times it) is integrated again
        with the time step halved; the finer run is accepted when the two TE(t) agree
        to this at every recorded angle, else the halving goes on.  A run that follows a
        failed integration is always checked so, against the next halving.  None
        switches the check off (for convergence studies).
    predictor : where each time step's Newton iteration starts, one of
        :data:`PREDICTORS`: "extrapolation" (the default; the parabola through the
        last three displacements) or "newmark" (the Newmark predictor).  The solution
        is the same to the Newton tolerance.

    The result is recorded on the requested grid whatever the time step;
    ``options["time_steps_per_crank_rev"]`` says which one it took, and
    ``options["failed_integrations"]`` and ``options["resolution_checks"]`` how.

    Raises :class:`ConvergenceError` when the finest integration fails, or when the
    resolution check still finds a change beyond the tolerance at the finest step.

    Example
    -------
    >>> from rvmodel import build_model
    >>> result = solve_dynamic(build_model(), steps_per_crank_rev=16, run_in_revolutions=0.01)
    >>> result.solver, result.options["time_steps_per_crank_rev"]
    ('dynamic', 16)
    """
    outcome, = solve_dynamic_batch([model], steps_per_crank_rev=steps_per_crank_rev,
                                   numerical_damping=numerical_damping, run_in_revolutions=run_in_revolutions,
                                   xtol=xtol, ftol=ftol, max_iter=max_iter, max_refinements=max_refinements,
                                   min_refinements=min_refinements,
                                   resolution_tolerance_arcsec=resolution_tolerance_arcsec, predictor=predictor)
    if isinstance(outcome, ConvergenceError):
        raise outcome
    return outcome


def solve_dynamic_batch(models: list[ReducerModel], *, steps_per_crank_rev: int = DEFAULT_DYNAMIC_STEPS,
                        numerical_damping: float = 0.05, run_in_revolutions: float = 0.125,
                        xtol: float = 1e-14, ftol: float = 1e-8, max_iter: int = 60,
                        max_refinements: int = 5, min_refinements: int = 0,
                        resolution_tolerance_arcsec: float | None = DEFAULT_RESOLUTION_TOLERANCE,
                        predictor: str = "extrapolation") -> list:
    """:func:`solve_dynamic` for many models at once: one entry per model, its
    :class:`SolverResult` or the :class:`ConvergenceError` that solve_dynamic raises.

    Models that differ only in their errors (the error sets of a tolerance study) are
    integrated ``LANES`` at a time, in lockstep on SIMD lanes (:mod:`rvmodel.numerics.lanes`);
    each still takes its own Newton steps and its own refinements, and its result is
    the one :func:`solve_dynamic` gives it, bit for bit, whatever the models beside it.
    Options as for :func:`solve_dynamic`.

    Example
    -------
    >>> from rvmodel import build_model, ErrorSet
    >>> models = [build_model(None, ErrorSet.from_dict({"carrier_hole": {"magnitude_um": e}})) for e in (1.0, 2.0)]
    >>> [r.options["time_steps_per_crank_rev"] for r in solve_dynamic_batch(
    ...     models, steps_per_crank_rev=16, run_in_revolutions=0.01)]
    [16, 16]
    """
    check_dynamic_options(numerical_damping=numerical_damping, run_in_revolutions=run_in_revolutions,
                          max_refinements=max_refinements, min_refinements=min_refinements,
                          resolution_tolerance_arcsec=resolution_tolerance_arcsec, predictor=predictor)
    ensure_kernels_cached(("dynamic",))  # before the time loop first runs in this process
    gamma, beta = newmark_coefficients(numerical_damping)
    options = dict(numerical_damping=numerical_damping, run_in_revolutions=run_in_revolutions, xtol=xtol,
                   ftol=ftol, max_iter=max_iter, max_refinements=max_refinements, min_refinements=min_refinements,
                   resolution_tolerance_arcsec=resolution_tolerance_arcsec, predictor=predictor)
    runs = [_Refinement(model, steps_per_crank_rev, run_in_revolutions, resolution_tolerance_arcsec, options)
            for model in models]
    for refinement in range(min_refinements, max_refinements + 1):
        pending = [run for run in runs if run.outcome is None]
        for group in _lockstep_groups(pending):
            integrations = _integrate([run.model for run in group], group[0].n, group[0].n_run_in,
                                      2 ** refinement, gamma, beta, predictor == "extrapolation", xtol, ftol,
                                      max_iter)
            for run, integration in zip(group, integrations):
                run.take(refinement, integration, last=refinement == max_refinements)
    return [run.outcome for run in runs]


class _Refinement:
    """One model's way through the refinements of :func:`solve_dynamic` (its module
    docstring): each integration is handed to :meth:`take`, which decides whether it is
    the result, and sets ``outcome`` (a SolverResult, or the ConvergenceError) once it is."""

    def __init__(self, model, steps_per_crank_rev, run_in_revolutions, tolerance, options):
        self.model = model
        self.steps_per_crank_rev = steps_per_crank_rev
        self.tolerance = tolerance
        self.options = options
        self.angles = output_angles(model, steps_per_crank_rev)
        self.n = self.angles.size
        self.n_run_in = int(round(run_in_revolutions * self.n))
        self.failures, self.checks = [], []
        self.tried = []  # a line per integration, in the order taken (the time step grows)
        self.previous = None  # TE of the last integration the check did not accept
        self.outcome = None

    def take(self, refinement: int, integration, last: bool) -> None:
        time_steps = self.steps_per_crank_rev * 2 ** refinement
        tolerance, angles = self.tolerance, self.angles
        if isinstance(integration, ConvergenceError):
            self.failures.append(f"{time_steps} steps per crank revolution: {integration}")
            self.tried.append(self.failures[-1])
            self.previous = None
            if last:
                if len(self.tried) > 1:
                    integration.add_note(_attempts(self.tried))
                self.outcome = integration
            return
        q_out, iterations, residuals, te_steps, steps_alone = integration
        te = q_out[:, OUTPUT_ROTATION]
        checks = self.checks
        if tolerance is None:
            accepted = True
        elif self.previous is not None:
            change = np.abs(te - self.previous)
            k = int(np.argmax(change))
            checks.append(dict(test="halving", time_steps_per_crank_rev=time_steps,
                               te_arcsec=float(change[k] * ARCSEC_PER_RAD), limit_arcsec=tolerance,
                               output_angle_deg=float(np.degrees(angles[k]))))
            accepted = checks[-1]["te_arcsec"] <= tolerance
        elif self.failures:
            # a time step that failed is too close for a spike test to vouch for this
            # one: it is checked against the next halving instead
            checks.append(dict(test="after_failure", time_steps_per_crank_rev=time_steps, te_arcsec=np.nan,
                               limit_arcsec=tolerance, output_angle_deg=0.0))
            accepted = False
        else:
            spike, k = te_spike(te_steps)
            substeps = 2 ** refinement
            checks.append(dict(test="spike", time_steps_per_crank_rev=time_steps,
                               te_arcsec=spike * ARCSEC_PER_RAD, limit_arcsec=SPIKE_FACTOR * tolerance,
                               output_angle_deg=float(np.degrees(angles[0] + (k + 2) * (angles[1] - angles[0])
                                                                 / substeps))))
            accepted = checks[-1]["te_arcsec"] <= checks[-1]["limit_arcsec"]
        if tolerance is not None:
            self.tried.append(_check_line(checks[-1]))
        if accepted:
            model = self.model
            self.outcome = SolverResult(solver="dynamic", output_angle=angles, time=angles / model.carrier_speed,
                                        q=q_out, newton_iterations=iterations, residual_norm=residuals,
                                        steps_per_crank_rev=self.steps_per_crank_rev, model=model,
                                        options=dict(self.options, time_steps_per_crank_rev=time_steps,
                                                     failed_integrations=self.failures, resolution_checks=checks,
                                                     steps_solved_alone=steps_alone))
            return
        self.previous = te
        if last:
            check = checks[-1]  # the finest run's
            error = ConvergenceError("dynamic", time_steps, np.radians(check["output_angle_deg"]),
                                     RESOLUTION_UNCONVERGED, check["te_arcsec"] / ARCSEC_PER_RAD)
            error.add_note(_attempts(self.tried))
            self.outcome = error


def check_dynamic_options(where: str = "", **options) -> None:
    """Raise ValueError naming the option (prefixed by ``where``) for a value
    :func:`solve_dynamic` refuses, among numerical_damping, run_in_revolutions,
    max_refinements, min_refinements, resolution_tolerance_arcsec and predictor, so that a
    configuration can be checked before any run.

    >>> check_dynamic_options("scenario.solver.", max_refinements=-1)
    Traceback (most recent call last):
    ...
    ValueError: scenario.solver.max_refinements: expected an integer >= 0, got -1
    """
    def integer(value):
        return isinstance(value, (int, np.integer)) and not isinstance(value, bool)

    def number(value):
        return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)

    unknown = set(options) - set(_DYNAMIC_OPTIONS)
    if unknown:
        raise ValueError(f"{where}{sorted(unknown)[0]}: not an option of the dynamic solver; expected one of "
                         f"{list(_DYNAMIC_OPTIONS)}")
    if "numerical_damping" in options:
        a = options["numerical_damping"]
        if not (number(a) and 0.0 <= a < 0.5):
            raise ValueError(f"{where}numerical_damping: expected 0 <= a < 0.5, got {a!r}")
    if "run_in_revolutions" in options:
        value = options["run_in_revolutions"]
        if not (number(value) and 0 <= value < np.inf):
            raise ValueError(f"{where}run_in_revolutions: expected a number >= 0, got {value!r}")
    top = options.get("max_refinements", 0)
    if "max_refinements" in options and not (integer(top) and top >= 0):
        raise ValueError(f"{where}max_refinements: expected an integer >= 0, got {top!r}")
    if "min_refinements" in options:
        value = options["min_refinements"]
        if not (integer(value) and 0 <= value <= top):
            raise ValueError(f"{where}min_refinements: expected an integer from 0 to max_refinements = {top!r}, "
                             f"got {value!r}")
    if "resolution_tolerance_arcsec" in options:
        value = options["resolution_tolerance_arcsec"]
        if value is not None and not (number(value) and 0 < value < np.inf):
            raise ValueError(f"{where}resolution_tolerance_arcsec: expected a number > 0 (arcsec) or None, "
                             f"got {value!r}")
    if "predictor" in options and options["predictor"] not in PREDICTORS:
        raise ValueError(f"{where}predictor: expected one of {list(PREDICTORS)}, got {options['predictor']!r}")


_DYNAMIC_OPTIONS = ("numerical_damping", "run_in_revolutions", "max_refinements", "min_refinements",
                    "resolution_tolerance_arcsec", "predictor")


def te_spike(te_steps: np.ndarray) -> tuple[float, int]:
    """The largest |fourth difference| of TE over consecutive time steps (rad), and
    the index of the step it centres on, less 2.

    A one-step spike of height H has a fourth difference of 6 H at its centre; where
    the time step resolves TE it is h^4 |d^4 TE/dt^4|, orders of magnitude smaller.

    >>> te_spike(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]))
    (6.0, 1)
    """
    if te_steps.size < 5:
        return 0.0, 0
    fourth = np.abs(te_steps[4:] - 4 * te_steps[3:-1] + 6 * te_steps[2:-2] - 4 * te_steps[1:-3] + te_steps[:-4])
    k = int(np.argmax(fourth))
    return float(fourth[k]), k


def _check_line(check: dict) -> str:
    """One resolution check, for the error's notes."""
    if check["test"] == "after_failure":
        what = "ran, after a failed integration: to be confirmed by the next halving"
    else:
        test = {"spike": "a one-step TE spike (fourth difference) of", "halving": "halving the time step changes TE by"}
        what = (f"{test[check['test']]} {check['te_arcsec']:.3g} arcsec at {check['output_angle_deg']:.4f} deg "
                f"(limit {check['limit_arcsec']:.3g})")
    return f"{check['time_steps_per_crank_rev']} steps per crank revolution: {what}"


def _attempts(tried: list[str]) -> str:
    return "Integrations tried:\n  " + "\n  ".join(tried)


def _lockstep_key(model: ReducerModel) -> bytes:
    """What models integrated in lockstep must share: everything but their errors."""
    t = model.table
    p = model.parameters
    parts = [model.geo, model.pin_directions, model.planet_directions, model.disc_directions, model.mass,
             model.load, model.regularisation, model.length_scale, t.kind, t.law, t.constant, t.series,
             t.compression_only,
             t.dofs, t.n_local, np.array([model.carrier_speed, p.damping_ratio, p.damping_ramp_depth])]
    return b"".join(np.ascontiguousarray(part).tobytes() for part in parts)


def _lockstep_groups(runs: list) -> list[list]:
    """The runs in groups of at most LANES that can be integrated in lockstep, in order."""
    by_key = {}
    for run in runs:
        by_key.setdefault(_lockstep_key(run.model), []).append(run)
    return [group[k:k + LANES] for group in by_key.values() for k in range(0, len(group), LANES)]


def _integrate(models: list[ReducerModel], n: int, n_run_in: int, substeps: int, gamma, beta, extrapolate: bool,
               xtol, ftol, max_iter) -> list:
    """One Newmark integration of up to LANES models in lockstep: ``n_run_in`` + ``n`` - 1
    recorded steps of 2 pi / n of the carrier, each taken in ``substeps`` time steps.
    Per model, (q, iterations, residuals) on the n recorded angles and TE at every time
    step of the recorded revolution, or the ConvergenceError of its failure."""
    # the carrier turns the way its speed says: dt = dtheta / omega > 0 (output_angles' direction)
    dtheta = math.copysign(2 * np.pi / (n * substeps), models[0].carrier_speed)
    theta0 = -n_run_in * substeps * dtheta
    outcomes = []
    for model in models:
        try:
            outcomes.append(_quasistatic_start(model, theta0, dtheta, xtol, ftol, max_iter))
        except ConvergenceError as error:
            outcomes.append(error)
    live = np.array([k < len(models) and not isinstance(outcomes[k], ConvergenceError) for k in range(LANES)])
    if not live.any():
        return outcomes
    lead = models[int(np.argmax(live))]
    lane_models = [models[k] if live[k] else lead for k in range(LANES)]
    starts = [outcomes[k] if live[k] else outcomes[int(np.argmax(live))] for k in range(LANES)]
    q0, v0, a0 = (np.ascontiguousarray(np.stack([start[i] for start in starts], axis=1)) for i in range(3))
    q_out = tuple(np.empty((n, N_DOF)) for _ in range(LANES))
    iterations = np.zeros((LANES, n), np.int64)
    residuals = np.zeros((LANES, n))
    for k in range(LANES):
        q_out[k][0] = q0[:, k]  # overwritten by the run-in's last step when there is a run-in
    te_steps = np.empty((LANES, (n - 1) * substeps + 1))
    te_steps[:, 0] = q0[OUTPUT_ROTATION]  # overwritten by the run-in's last step when there is a run-in
    failed = np.empty((4, LANES))
    t = lead.table
    p = lead.parameters
    with slp_vectorization():  # the lockstep kernels need it (rvmodel/numerics/jit.py); compiled once
        _newmark_sweep(
            live, theta0, dtheta, (n_run_in + n - 1) * substeps, n_run_in * substeps, substeps, q0, v0, a0,
            lead.carrier_speed, gamma, beta, extrapolate, lead.geo, lead.planet_directions, lead.disc_directions,
            lead.pin_directions, np.stack([m.err_vectors for m in lane_models]),
            np.stack([m.err_pins for m in lane_models]), np.stack([m.profile for m in lane_models]),
            np.stack([m.profile_orders for m in lane_models]),
            System(lead.mass, lead.load, t.arrays(), lead.regularisation, lead.length_scale, p.damping_ratio,
                   p.damping_ramp_depth),
            np.stack([m.table.clearance for m in lane_models]),
            NewtonControls(xtol, ftol, max_iter, DYNAMIC_CHORD_STEP), q_out, iterations, residuals, te_steps, failed)
    for k in range(len(models)):
        if not live[k]:
            continue
        if failed[0, k] >= 0:
            step = int(failed[0, k])
            outcomes[k] = ConvergenceError("dynamic", step, float(theta0 + step * dtheta), int(failed[1, k]),
                                           float(failed[2, k]))
        else:
            # copies of the small records: a view would keep the whole batch's arrays alive with each result
            outcomes[k] = (q_out[k], iterations[k].copy(), residuals[k].copy(), te_steps[k].copy(),
                           int(failed[3, k]))
    return outcomes
