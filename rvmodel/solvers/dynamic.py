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
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel

from ..assembly import newton_solve, newton_workspace, reduced_masses
from ..elements import (CARRIER_DOFS, N_DOF, N_ELEMENTS, N_PIN_CONTACTS, element_geometry_and_rates,
                        nominal_acceleration, scatter_pin_rows)
from ..model import ReducerModel
from .quasistatic import output_angles, static_equilibrium
from ..metrics import ARCSEC_PER_RAD
from .result import SolverResult, ConvergenceError, MOTION_UNSTABLE, RESOLUTION_UNCONVERGED

__all__ = ["solve_dynamic", "DEFAULT_DYNAMIC_STEPS", "newmark_coefficients", "te_spike", "check_dynamic_options"]

DEFAULT_DYNAMIC_STEPS = 400  # per crank revolution: ~10 per pin-passing period
# Newton-chord switch (m; newton_solve): the Newmark predictor lands within a few 1e-8 m,
# close enough for chord steps from the first tangent to contract fast
DYNAMIC_CHORD_STEP = 1e-7
# m (rotations times the reference length): physical deviations are tens of um (errors,
# clearances, the wind-up: ~25 um at rated load); a larger one is a run-away integration
DEVIATION_LIMIT = 5e-3
OUTPUT_ROTATION = CARRIER_DOFS[2]  # the DOF whose deviation is TE
DEFAULT_RESOLUTION_TOLERANCE = 0.5  # arcsec of TE; see the module docstring
SPIKE_FACTOR = 6.0  # a one-step spike of height H has a fourth difference of 6 H


def newmark_coefficients(numerical_damping: float) -> tuple[float, float]:
    """(gamma, beta) = (1/2 + a, (1 + a)^2 / 4)."""
    check_dynamic_options(numerical_damping=numerical_damping)
    return 0.5 + numerical_damping, (1.0 + numerical_damping) ** 2 / 4.0


@kernel()
def _newmark_sweep(theta0, dtheta, n_steps, record_offset, record_every, q0, v0, a0, omega, gamma, beta, geo,
                   planet_directions,
                   disc_directions, pin_directions, err_vectors, err_pins, profile, profile_orders, mass, f_ext, table,
                   zeta, ramp_depth, regularisation, length_scale, xtol, ftol, max_iter, chord_step, q_out, iterations,
                   residuals, te_steps):
    kind, _, _, _, _, dofs, n_local = table
    n_el = kind.shape[0]
    n = q0.shape[0]
    A = np.empty((n_el, 2, 6))
    b = np.empty((n_el, 2))
    Adot = np.empty((n_el, 2, 6))
    bdot = np.empty((n_el, 2))
    pins = np.empty((4, N_PIN_CONTACTS))
    pin_rates = np.empty((4, N_PIN_CONTACTS))
    m_eq = np.empty(n_el)
    inverse_mass = 1.0 / mass
    a_nom = np.empty(n)
    acc_const = np.empty(n)
    vel_const = np.empty(n)
    q = q0.copy()
    v = v0.copy()
    a = a0.copy()
    q_prev = np.empty(n)
    vectors, matrices, groups, crank_system, element_work = newton_workspace(n)
    most_iterations = 0
    worst_residual = 0.0
    dt = dtheta / omega
    c0 = 1.0 / (beta * dt * dt)
    c1 = gamma / (beta * dt)
    for step in range(1, n_steps + 1):
        theta = theta0 + step * dtheta
        element_geometry_and_rates(theta, omega, geo, planet_directions, disc_directions, pin_directions, err_vectors,
                                   err_pins, profile, profile_orders, A, b, pins, Adot, bdot, pin_rates)
        reduced_masses(A, pins, kind, dofs, n_local, inverse_mass, m_eq)
        nominal_acceleration(theta, geo, planet_directions, disc_directions, omega, a_nom)
        for i in range(n):
            q_prev[i] = q[i]
            acc_const[i] = -c0 * q[i] - c0 * dt * v[i] - (0.5 / beta - 1.0) * a[i] + a_nom[i]
            vel_const[i] = -c1 * q[i] + (1.0 - gamma / beta) * v[i] + dt * (1.0 - 0.5 * gamma / beta) * a[i]
            q[i] = q[i] + dt * v[i] + 0.5 * dt * dt * a[i]
        status, iters, res = newton_solve(q, mass, c0, acc_const, c1, vel_const, f_ext, A, b, Adot, bdot, pins,
                                          pin_rates, table, m_eq, zeta, ramp_depth, regularisation, True,
                                          length_scale, xtol, ftol, max_iter, chord_step, vectors, matrices,
                                          groups, crank_system, element_work)
        if status != 0:
            return step, status, res
        deviation = 0.0
        for i in range(n):
            a_new = c0 * (q[i] - q_prev[i]) - c0 * dt * v[i] - (0.5 / beta - 1.0) * a[i]
            v[i] = v[i] + dt * ((1.0 - gamma) * a[i] + gamma * a_new)
            a[i] = a_new
            deviation = max(deviation, abs(q[i]) * length_scale[i])
        if deviation > DEVIATION_LIMIT:
            return step, MOTION_UNSTABLE, deviation
        most_iterations = max(most_iterations, iters)
        worst_residual = max(worst_residual, res)
        if step >= record_offset:
            te_steps[step - record_offset] = q[OUTPUT_ROTATION]
        if step >= record_offset and (step - record_offset) % record_every == 0:
            k = (step - record_offset) // record_every
            q_out[k] = q
            iterations[k] = most_iterations  # the most over the substeps since the last record
            residuals[k] = worst_residual
            most_iterations = 0
            worst_residual = 0.0
    return -1, 0, 0.0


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
                  resolution_tolerance_arcsec: float | None = DEFAULT_RESOLUTION_TOLERANCE) -> SolverResult:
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
    check_dynamic_options(numerical_damping=numerical_damping, run_in_revolutions=run_in_revolutions,
                          max_refinements=max_refinements, min_refinements=min_refinements,
                          resolution_tolerance_arcsec=resolution_tolerance_arcsec)
    gamma, beta = newmark_coefficients(numerical_damping)
    tolerance = resolution_tolerance_arcsec
    angles = output_angles(model, steps_per_crank_rev)
    n = angles.size
    n_run_in = int(round(run_in_revolutions * n))
    failures, checks = [], []
    tried = []  # a line per integration, in the order taken (the time step grows)
    previous = None  # TE of the last integration the check did not accept
    for refinement in range(min_refinements, max_refinements + 1):
        substeps = 2 ** refinement
        time_steps = steps_per_crank_rev * substeps
        try:
            q_out, iterations, residuals, te_steps = _integrate(model, n, n_run_in, substeps, gamma, beta,
                                                                xtol, ftol, max_iter)
        except ConvergenceError as error:
            failures.append(f"{time_steps} steps per crank revolution: {error}")
            tried.append(failures[-1])
            previous = None
            if refinement == max_refinements:
                if len(tried) > 1:
                    error.add_note(_attempts(tried))
                raise
            continue
        te = q_out[:, OUTPUT_ROTATION]
        if tolerance is None:
            accepted = True
        elif previous is not None:
            change = np.abs(te - previous)
            k = int(np.argmax(change))
            checks.append(dict(test="halving", time_steps_per_crank_rev=time_steps,
                               te_arcsec=float(change[k] * ARCSEC_PER_RAD), limit_arcsec=tolerance,
                               output_angle_deg=float(np.degrees(angles[k]))))
            accepted = checks[-1]["te_arcsec"] <= tolerance
        elif failures:
            # a time step that failed is too close for a spike test to vouch for this
            # one: it is checked against the next halving instead
            checks.append(dict(test="after_failure", time_steps_per_crank_rev=time_steps, te_arcsec=np.nan,
                               limit_arcsec=tolerance, output_angle_deg=0.0))
            accepted = False
        else:
            spike, k = te_spike(te_steps)
            checks.append(dict(test="spike", time_steps_per_crank_rev=time_steps,
                               te_arcsec=spike * ARCSEC_PER_RAD, limit_arcsec=SPIKE_FACTOR * tolerance,
                               output_angle_deg=float(np.degrees(angles[0] + (k + 2) * (angles[1] - angles[0])
                                                                 / substeps))))
            accepted = checks[-1]["te_arcsec"] <= checks[-1]["limit_arcsec"]
        if tolerance is not None:
            tried.append(_check_line(checks[-1]))
        if accepted:
            return SolverResult(solver="dynamic", output_angle=angles, time=angles / model.carrier_speed, q=q_out,
                                newton_iterations=iterations, residual_norm=residuals,
                                steps_per_crank_rev=steps_per_crank_rev, model=model,
                                options=dict(numerical_damping=numerical_damping,
                                             run_in_revolutions=run_in_revolutions, xtol=xtol, ftol=ftol,
                                             max_iter=max_iter, max_refinements=max_refinements,
                                             min_refinements=min_refinements,
                                             resolution_tolerance_arcsec=tolerance,
                                             time_steps_per_crank_rev=time_steps, failed_integrations=failures,
                                             resolution_checks=checks))
        previous = te
    last = checks[-1]  # the finest run's
    error = ConvergenceError("dynamic", time_steps, np.radians(last["output_angle_deg"]), RESOLUTION_UNCONVERGED,
                             last["te_arcsec"] / ARCSEC_PER_RAD)
    error.add_note(_attempts(tried))
    raise error


def check_dynamic_options(where: str = "", **options) -> None:
    """Raise ValueError naming the option (prefixed by ``where``) for a value
    :func:`solve_dynamic` refuses, among numerical_damping, run_in_revolutions,
    max_refinements, min_refinements and resolution_tolerance_arcsec, so that a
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


_DYNAMIC_OPTIONS = ("numerical_damping", "run_in_revolutions", "max_refinements", "min_refinements",
                    "resolution_tolerance_arcsec")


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


def _integrate(model: ReducerModel, n: int, n_run_in: int, substeps: int, gamma, beta, xtol, ftol, max_iter):
    """One Newmark integration: ``n_run_in`` + ``n`` - 1 recorded steps of 2 pi / n of
    the carrier, each taken in ``substeps`` time steps; (q, iterations, residuals) on
    the n recorded angles, and TE at every time step of the recorded revolution.
    Raises ConvergenceError."""
    dtheta = 2 * np.pi / (n * substeps)
    theta0 = -n_run_in * substeps * dtheta
    q0, v0, a0 = _quasistatic_start(model, theta0, dtheta, xtol, ftol, max_iter)
    q_out = np.empty((n, N_DOF))
    iterations = np.zeros(n, np.int64)
    residuals = np.zeros(n)
    q_out[0] = q0  # overwritten by the run-in's last step when there is a run-in
    t = model.table
    p = model.parameters
    te_steps = np.empty((n - 1) * substeps + 1)
    te_steps[0] = q0[OUTPUT_ROTATION]  # overwritten by the run-in's last step when there is a run-in
    failed, status, res = _newmark_sweep(
        theta0, dtheta, (n_run_in + n - 1) * substeps, n_run_in * substeps, substeps, q0, v0, a0,
        model.carrier_speed, gamma, beta, model.geo, model.planet_directions, model.disc_directions,
        model.pin_directions, model.err_vectors, model.err_pins, model.profile, model.profile_orders, model.mass,
        model.load, t.arrays(), p.damping_ratio, p.damping_ramp_depth, model.regularisation, model.length_scale,
        xtol, ftol, max_iter, DYNAMIC_CHORD_STEP, q_out, iterations, residuals, te_steps)
    if failed >= 0:
        raise ConvergenceError("dynamic", int(failed), float(theta0 + failed * dtheta), int(status), float(res))
    return q_out, iterations, residuals, te_steps
