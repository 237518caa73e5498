"""The torsion test: the input locked, a torque on the output swept quasi-statically.

This is how a reducer catalogue measures lost motion and torsional rigidity.  The
input is held (the sun's rotation and every nominal angle stay those of one output
angle) and a torque on the carrier is taken through a load path, usually
0 -> +T_r -> -T_r -> +T_r (:func:`torsion_load_path`).  At each point of the path
the static equilibrium is solved by the quasi-static solver's Newton iteration
(:func:`rvmodel.solvers.quasistatic.static_equilibrium`), started from the point
before: the path is followed by continuation, exactly as the quasi-static solver
follows the output angle.  The figures the catalogue reads off the curve are in
:mod:`rvmodel.study.torsion`.

Without friction every force law is monotone and the static problem convex, so the
twist is a function of the torque alone: the loading and unloading branches
coincide and the hysteresis loss is zero (docs/model.md, "The torsion test").

Signs.  The torque is a load torque in the sense of
:attr:`rvmodel.reducer.parameters.OperatingPoint.load_torque` (positive loads the drive
flanks) and the twist is the carrier's wind-up in the torque's sense, -u_ca, so
that twist and torque have one sign, as in :func:`rvmodel.study.stiffness.load_sweep`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rvmodel.reducer.elements import CARRIER_DOFS, N_DOF
from rvmodel.study.torsion import LOST_MOTION_FRACTION
from rvmodel.reducer.model import ReducerModel
from rvmodel.solvers.quasistatic import static_newton
from rvmodel.solvers.result import ConvergenceError
from rvmodel.numerics.newton import NEWTON_CONVERGED

__all__ = ["TorsionResult", "solve_torsion", "torsion_load_path", "DEFAULT_POINTS_PER_QUARTER"]

#: Torque steps from 0 to T_r: the path 0 -> +T_r -> -T_r -> +T_r has 5 n + 1 points (81), and
#: five more at +-3 % of T_r.
DEFAULT_POINTS_PER_QUARTER = 16
#: How many times a torque step whose Newton iteration fails is halved before giving up.
MAX_STEP_HALVINGS = 6
#: The iteration budget, in multiples of max_iter, of the slow fallback (_continue): a point
#: near zero torque with a floating crank shaft converges, slowly.
SLOW_ITERATIONS = 20


def torsion_load_path(rated_torque: float, points_per_quarter: int = DEFAULT_POINTS_PER_QUARTER) -> np.ndarray:
    """The catalogue's load path 0 -> +T_r -> -T_r -> +T_r (N m): equal steps of T_r / n,
    n = ``points_per_quarter`` (5 n + 1 points), and the torques at which the catalogue
    reads its figures, +-3 % and +-50 % of T_r, where the steps miss them.  The twist
    jumps across a clearance at zero torque, so the lost motion's points must be solved,
    not interpolated between steps.

    >>> torsion_load_path(100.0, 2).tolist()
    [0.0, 3.0, 50.0, 100.0, 50.0, 3.0, 0.0, -3.0, -50.0, -100.0, -50.0, -3.0, 0.0, 3.0, 50.0, 100.0]
    """
    if not (isinstance(points_per_quarter, (int, np.integer)) and not isinstance(points_per_quarter, bool)
            and points_per_quarter >= 1):
        raise ValueError(f"points_per_quarter: expected an integer >= 1 (torque steps from 0 to the rated torque), "
                         f"got {points_per_quarter!r}")
    rated_torque = float(rated_torque)
    if not (np.isfinite(rated_torque) and rated_torque > 0):
        raise ValueError(f"rated_torque: expected a positive torque (N m), got {rated_torque!r}")
    n = int(points_per_quarter)
    steps = np.arange(-n, n + 1) / n
    reading = np.array([-0.5, -LOST_MOTION_FRACTION, LOST_MOTION_FRACTION, 0.5])
    levels = np.unique(np.concatenate([steps, reading]))  # every fraction of the path, rising
    up, down = levels[levels >= 0], levels[::-1]
    fractions = np.concatenate([up, down[1:], levels[1:]])
    return fractions * rated_torque


@dataclass
class TorsionResult:
    """The torsion test's curves: one per output angle at which the input is locked.

    Attributes
    ----------
    torque : (points,) the load path, N m (load-torque sense)
    output_angle : (angles,) rad
    twist : (angles, points) the carrier's wind-up, rad, in the torque's sense
    q : (angles, points, 20) the DOFs at every point
    newton_iterations : (angles, points)
    model : the model solved (its operating load is not used: the path is the load)
    """

    torque: np.ndarray
    output_angle: np.ndarray
    twist: np.ndarray
    q: np.ndarray
    newton_iterations: np.ndarray
    model: ReducerModel
    options: dict = field(default_factory=dict)

    @property
    def mean_twist(self) -> np.ndarray:
        """The twist at each point averaged over the output angles (rad): for angles evenly
        over a revolution, the mean wind-up that :func:`rvmodel.study.stiffness.load_sweep` reads."""
        return self.twist.mean(axis=0)


def _check_points(name: str, values) -> np.ndarray:
    array = np.atleast_1d(np.asarray(values, dtype=float))
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name}: expected at least one point, got {values!r}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected finite numbers, got {values!r}")
    return array


def solve_torsion(model: ReducerModel, torques, output_angles_deg=0.0, *, xtol: float = 1e-14,
                  ftol: float = 1e-8, max_iter: int = 60) -> TorsionResult:
    """The torsion test: the static twist along the load path ``torques`` (N m) with the
    input locked at each of ``output_angles_deg``.

    Each point starts Newton from the one before (the first from the unloaded reducer);
    a point where Newton fails from there is reached in halved torque steps.

    Parameters
    ----------
    model : the reducer model (:func:`rvmodel.reducer.model.build_model`); its errors and
        parameters are used, its operating load is replaced by the path
    torques : the load path (N m), e.g. :func:`torsion_load_path`
    output_angles_deg : the output angle(s) at which the input is locked
    xtol, ftol, max_iter : Newton tolerances, as for the quasi-static solver

    Example
    -------
    >>> from rvmodel import build_model
    >>> result = solve_torsion(build_model(), torsion_load_path(784.0, 2), [0.0])
    >>> result.twist.shape, bool(result.twist[0, 2] > result.twist[0, 1] > 0)
    ((1, 16), True)
    """
    torques = _check_points("torques", torques)
    angles = np.radians(_check_points("output_angles_deg", output_angles_deg))
    direction = np.zeros(N_DOF)
    direction[CARRIER_DOFS[2]] = -1.0  # a load torque resists the counter-clockwise motion (build_model)
    twist = np.empty((angles.size, torques.size))
    q_all = np.empty((angles.size, torques.size, N_DOF))
    iterations = np.zeros((angles.size, torques.size), np.int64)
    for a, theta in enumerate(angles):
        A, b = model.geometry_at(theta)
        q = np.zeros(N_DOF)
        previous = 0.0
        solved = {}  # torque -> the equilibrium found there (a start where continuation crawls)
        for p, torque in enumerate(torques):
            q, iterations[a, p] = _continue(model, q, A, b, direction, previous, torque, theta, xtol, ftol, max_iter,
                                            solved)
            solved[float(torque)] = q
            previous = torque
            q_all[a, p] = q
            twist[a, p] = -model.output_twist(q[CARRIER_DOFS[2]], torque)
    return TorsionResult(torque=torques, output_angle=angles, twist=twist, q=q_all, newton_iterations=iterations,
                         model=model, options=dict(xtol=xtol, ftol=ftol, max_iter=max_iter))


def _continue(model, q, A, b, direction, start, end, theta, xtol, ftol, max_iter, solved):
    """Equilibrium at torque ``end`` from the one at ``start`` (state q): one Newton solve;
    where that fails, Newton from the equilibrium already found at the nearest torque of
    ``solved`` (torque -> q); then Newton from q with SLOW_ITERATIONS x ``max_iter``
    iterations; then the step taken in halves (down to 2^-MAX_STEP_HALVINGS of it).

    The other start finds the same point: without friction the static problem is convex,
    with one solution per torque.  The fallbacks are needed near zero torque with a crank
    shaft free in both its bearings' clearances (cam bore and crank hole): only the
    regularisation springs hold it there, and Newton takes a few hundred iterations to
    the equilibrium (270 for 5 um of cam bore and crank-hole clearance, backlash and cam
    eccentricity together); from the same torque's equilibrium found before it takes none."""
    trial = q.copy()
    status, iters, _ = static_newton(model, trial, A, b, end * direction, xtol, ftol, max_iter)
    if status == NEWTON_CONVERGED:
        return trial, iters
    total = iters
    starts = [solved[min(solved, key=lambda torque: abs(torque - end))]] if solved else []
    for begin, budget in [(s, max_iter) for s in starts] + [(q, SLOW_ITERATIONS * max_iter)]:
        trial = begin.copy()
        status, iters, _ = static_newton(model, trial, A, b, end * direction, xtol, ftol, budget)
        total += iters
        if status == NEWTON_CONVERGED:
            return trial, total
    pieces = 2
    while True:
        trial = q.copy()
        for k in range(1, pieces + 1):
            torque = start + (end - start) * k / pieces
            status, iters, res = static_newton(model, trial, A, b, torque * direction, xtol, ftol, max_iter)
            total += iters
            if status != NEWTON_CONVERGED:
                break
        else:
            return trial, total
        if pieces >= 2 ** MAX_STEP_HALVINGS:
            raise ConvergenceError("torsion", 0, theta, status, res)
        pieces *= 2
