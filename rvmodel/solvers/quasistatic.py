"""Quasi-static solver: static equilibrium F_int(q, theta_c) = F_ext at each
output angle, continued from the previous angle (docs/model.md, "Quasi-static solver").

The static problem is convex (every force law is monotone), so its solution
is unique; continuation only supplies Newton's start.  At the first angle the
load is ramped in from the solution of a linearised, bilateral model.
"""

from __future__ import annotations

import numpy as np

from rvmodel.numerics.jit import kernel

from rvmodel.numerics.assembly import Elements, Newmark, System, statics
from rvmodel.numerics.newton import NewtonControls, newton_solve, newton_workspace, NEWTON_CONVERGED
from rvmodel.reducer.elements import N_DOF, N_ELEMENTS, N_PIN_CONTACTS, VECTOR, LINEAR, element_geometry, gather_pin_rows
from rvmodel.reducer.model import ReducerModel
from rvmodel.solvers.result import SolverResult, ConvergenceError

__all__ = ["solve_quasistatic", "static_equilibrium", "static_newton", "output_angles", "DEFAULT_QUASISTATIC_STEPS"]

# Per crank revolution.  The convergence study (benchmarks/convergence.py) puts max |TE|
# within 2e-4 of the doubled resolution from 16 on; finite-difference sensitivities want
# more (benchmarks/fd_convergence.py), which the analyses set themselves (64 by default).
DEFAULT_QUASISTATIC_STEPS = 32
# Newton-chord switch (m; newton_solve): the static steps start far from the solution (the
# pin passing is under-resolved), where chord steps contract slowly
QUASISTATIC_CHORD_STEP = 1e-9
SECANT_PENETRATION = 1e-6  # m, where the bilateral start linearises the Palmgren laws


def output_angles(model: ReducerModel, steps_per_crank_rev: int, start: float = 0.0) -> np.ndarray:
    """The recorded grid: one output revolution, ``steps_per_crank_rev`` per crank revolution,
    in the direction the carrier turns (decreasing angles at a negative output speed)."""
    if not (isinstance(steps_per_crank_rev, (int, np.integer)) and steps_per_crank_rev >= 4):
        raise ValueError(f"steps_per_crank_rev: expected an integer >= 4, got {steps_per_crank_rev!r}")
    crank_revs_per_output = abs(model.parameters.geometry.crank_ratio)
    n = int(round(crank_revs_per_output * steps_per_crank_rev))
    direction = 1.0 if model.carrier_speed > 0 else -1.0
    return start + direction * 2 * np.pi * np.arange(n) / n


def _bilateral_start(model: ReducerModel, A, b, f_ext) -> np.ndarray:
    """Solution of the model with every contact bilateral and linearised at a secant
    stiffness: a start from which Newton converges at any load."""
    t = model.table
    secant = np.where(t.law == LINEAR, t.constant,
                      (t.constant * SECANT_PENETRATION) ** (10 / 9) / SECANT_PENETRATION)
    # rows of the gaps as full DOF vectors: gap_r = rows[e, r] . q + b[e, r]
    rows = np.zeros((N_ELEMENTS, 2, N_DOF))
    element, local = np.nonzero(t.dofs >= 0)
    for r in range(2):
        rows[element, r, t.dofs[element, local]] = A[element, r, local]
    rows[t.kind != VECTOR, 1, :] = 0.0  # scalar elements have one gap row
    K = np.diag(model.regularisation.astype(float)) + np.einsum("e,erk,erl->kl", secant, rows, rows)
    rhs = f_ext - np.einsum("e,er,erk->k", secant, b * (rows.any(axis=2)), rows)
    return np.linalg.solve(K, rhs)


def _static_system(model, f_ext):
    """The :class:`~rvmodel.numerics.assembly.System` of a static solve under load f_ext (no damping)."""
    p = model.parameters
    return System(model.mass, f_ext, model.table.arrays(), model.regularisation, model.length_scale, p.damping_ratio,
                  p.damping_ramp_depth)


def static_newton(model, q, A, b, f_ext, xtol, ftol, max_iter):
    """Newton's iteration for the static equilibrium under load ``f_ext`` at the geometry ``A, b``,
    from ``q`` (updated in place).  Returns (status, iterations, residual norm) as
    :func:`~rvmodel.numerics.newton.newton_solve` does; the torsion test calls it along its load path."""
    pins = gather_pin_rows(A, b)
    # no rates: A, b stand in for A', b', which are not read without damping
    return _static_newton(q, _static_system(model, f_ext), statics(N_DOF),
                          Elements(A, b, A, b, pins, pins, np.zeros(N_ELEMENTS)),
                          NewtonControls(xtol, ftol, max_iter, QUASISTATIC_CHORD_STEP), newton_workspace(N_DOF))


@kernel()
def _static_newton(q, system, newmark, elements, controls, workspace):
    """newton_solve without damping, with ``damping`` the literal False of the sweep's call,
    so that the variant compiled for the sweep serves (from Python the flag would be a
    run-time one, and newton_solve and the assembly would be compiled again for it)."""
    return newton_solve(q, system, newmark, elements, False, controls, workspace)


def static_equilibrium(model: ReducerModel, theta_c: float, *, f_ext: np.ndarray | None = None,
                       q_guess: np.ndarray | None = None, load_ramp_steps: int = 4,
                       xtol: float = 1e-14, ftol: float = 1e-8, max_iter: int = 60) -> tuple[np.ndarray, int]:
    """Static equilibrium at one carrier angle.  Without ``q_guess`` the load is
    ramped in over ``load_ramp_steps`` stages from the bilateral linear start.

    Returns (q, Newton iterations).  Raises :class:`ConvergenceError`.
    """
    A, b = model.geometry_at(theta_c)
    f_ext = model.load if f_ext is None else f_ext
    if q_guess is not None:
        q = q_guess.astype(float).copy()
        status, iters, res = static_newton(model, q, A, b, f_ext, xtol, ftol, max_iter)
        if status != NEWTON_CONVERGED:
            raise ConvergenceError("quasistatic", 0, theta_c, status, res)
        return q, iters
    total = 0
    q = None
    for stage in range(1, load_ramp_steps + 1):
        stage_load = f_ext * (stage / load_ramp_steps)
        if q is None:
            q = _bilateral_start(model, A, b, stage_load)
        status, iters, res = static_newton(model, q, A, b, stage_load, xtol, ftol, max_iter)
        total += iters
        if status != NEWTON_CONVERGED:
            raise ConvergenceError("quasistatic", 0, theta_c, status, res)
    return q, total


@kernel()
def _sweep(angles, q0, geo, planet_directions, disc_directions, pin_directions, err_vectors, err_pins, profile, profile_orders,
           system, controls, q_out, iterations, residuals):
    """Continue the static equilibrium over ``angles``; returns the failing step or -1."""
    n_el = system.table[0].shape[0]
    A = np.empty((n_el, 2, 6))
    b = np.empty((n_el, 2))
    pins = np.empty((4, N_PIN_CONTACTS))
    m_eq = np.zeros(n_el)
    zeros = np.zeros(q0.shape[0])
    newmark = Newmark(0.0, zeros, 0.0, zeros)
    elements = Elements(A, b, A, b, pins, pins, m_eq)  # no rates: they are not read without damping
    workspace = newton_workspace(q0.shape[0])
    q = q0.copy()
    for step in range(angles.shape[0]):
        if step >= 3:
            for i in range(q.shape[0]):
                q[i] = 3.0 * (q_out[step - 1, i] - q_out[step - 2, i]) + q_out[step - 3, i]
        elif step == 2:
            for i in range(q.shape[0]):
                q[i] = 2.0 * q_out[step - 1, i] - q_out[step - 2, i]
        element_geometry(angles[step], geo, planet_directions, disc_directions, pin_directions, err_vectors, err_pins,
                         profile, profile_orders, A, b, pins)
        # damping a literal False: numba compiles the Newton loop without the dampers' branches
        status, iters, res = newton_solve(q, system, newmark, elements, False, controls, workspace)
        iterations[step] = iters
        residuals[step] = res
        if status != 0:
            return step, status
        q_out[step] = q
    return -1, 0


def solve_quasistatic(model: ReducerModel, *, steps_per_crank_rev: int = DEFAULT_QUASISTATIC_STEPS,
                      xtol: float = 1e-14, ftol: float = 1e-8, max_iter: int = 60,
                      load_ramp_steps: int = 4) -> SolverResult:
    """Quasi-static TE over one output revolution.

    Parameters
    ----------
    model : the reducer model (:func:`rvmodel.reducer.model.build_model`)
    steps_per_crank_rev : angular resolution; one output revolution is 40 crank revolutions
    xtol : Newton step tolerance (m; rotations times 0.05 m)
    ftol : residual tolerance (N; torques divided by 0.05 m)
    max_iter : Newton iterations allowed per angle
    load_ramp_steps : load stages at the first angle

    Returns
    -------
    SolverResult

    Example
    -------
    >>> from rvmodel import build_model
    >>> result = solve_quasistatic(build_model(), steps_per_crank_rev=8)
    >>> result.te.shape
    (320,)
    """
    angles = output_angles(model, steps_per_crank_rev)
    q0, _ = static_equilibrium(model, angles[0], load_ramp_steps=load_ramp_steps, xtol=xtol, ftol=ftol,
                               max_iter=max_iter)
    n = angles.size
    q_out = np.empty((n, N_DOF))
    iterations = np.zeros(n, np.int64)
    residuals = np.zeros(n)
    failed, status = _sweep(angles, q0, model.geo, model.planet_directions, model.disc_directions,
                            model.pin_directions, model.err_vectors, model.err_pins, model.profile, model.profile_orders,
                            _static_system(model, model.load),
                            NewtonControls(xtol, ftol, max_iter, QUASISTATIC_CHORD_STEP), q_out, iterations, residuals)
    if failed >= 0:
        raise ConvergenceError("quasistatic", int(failed), float(angles[failed]), int(status),
                               float(residuals[failed]))
    return SolverResult(solver="quasistatic", output_angle=angles, time=angles / model.carrier_speed, q=q_out,
                        newton_iterations=iterations, residual_norm=residuals,
                        steps_per_crank_rev=steps_per_crank_rev, model=model,
                        options=dict(xtol=xtol, ftol=ftol, max_iter=max_iter))
