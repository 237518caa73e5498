"""One model run from plain inputs: the entry point the CLI and the analyses use.

The analyses call :func:`simulate` or :func:`run_metrics` and never reach
inside a solver.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numbers

from rvmodel.reducer.errors import ErrorSet
from rvmodel.metrics import te_metrics
from rvmodel.reducer.model import build_model
from rvmodel.reducer.parameters import OperatingPoint, ReducerParameters
from rvmodel.study.torsion import TorsionSettings
from rvmodel.solvers import ConvergenceError, SolverResult, solve_dynamic, solve_dynamic_batch, solve_quasistatic
from rvmodel.io.validation import choice, integer, mapping, number, read_yaml

__all__ = ["SOLVERS", "simulate", "run_metrics", "run_metrics_batch", "SimulationConfig", "load_simulation_config",
           "normalised_config"]

SOLVERS = {"quasistatic": solve_quasistatic, "dynamic": solve_dynamic}


def simulate(errors: ErrorSet | None = None, parameters: ReducerParameters | None = None,
             operating: OperatingPoint | None = None, solver: str = "quasistatic", **options) -> SolverResult:
    """Build the model and solve it with the named solver ('quasistatic' or 'dynamic').

    ``options`` are the solver's keyword arguments (steps_per_crank_rev, tolerances, ...).

    >>> simulate(solver="quasistatic", steps_per_crank_rev=8).te.size
    320
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: expected one of {sorted(SOLVERS)}, got {solver!r}")
    return SOLVERS[solver](build_model(parameters, errors, operating), **options)


def run_metrics(errors: ErrorSet | None = None, parameters: ReducerParameters | None = None,
                operating: OperatingPoint | None = None, solver: str = "quasistatic", **options) -> dict:
    """The TE metrics (arcsec and urad) of one run, plus its Newton record and the time
    step it took (``time_steps_per_crank_rev``)."""
    return _result_metrics(simulate(errors, parameters, operating, solver, **options))


def run_metrics_batch(error_sets: list[ErrorSet], parameters: ReducerParameters | None = None,
                      operating: OperatingPoint | None = None, solver: str = "quasistatic", **options) -> list:
    """:func:`run_metrics` for many error sets: one entry per set, its metrics or the
    :class:`~rvmodel.solvers.ConvergenceError` of its run.  The dynamic solver
    integrates the sets together, in lockstep (:func:`~rvmodel.solvers.solve_dynamic_batch`);
    each set's numbers are the ones :func:`run_metrics` gives it.

    >>> [sorted(m)[:2] for m in run_metrics_batch([None, None], steps_per_crank_rev=8)]
    [['newton_iterations_max', 'te_max_abs_arcsec'], ['newton_iterations_max', 'te_max_abs_arcsec']]
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver: expected one of {sorted(SOLVERS)}, got {solver!r}")
    models = [build_model(parameters, errors, operating) for errors in error_sets]
    if solver == "dynamic":
        results = solve_dynamic_batch(models, **options)
    else:
        results = []
        for model in models:
            try:
                results.append(solve_quasistatic(model, **options))
            except ConvergenceError as error:
                results.append(error)
    return [result if isinstance(result, ConvergenceError) else _result_metrics(result) for result in results]


def _result_metrics(result: SolverResult) -> dict:
    metrics = te_metrics(result.te)
    metrics["newton_iterations_max"] = result.max_newton_iterations
    metrics["time_steps_per_crank_rev"] = result.time_steps_per_crank_rev
    return metrics


@dataclass
class SimulationConfig:
    """What one simulation needs, read from a config mapping:

    .. code-block:: yaml

        operating: {load_torque_n_m: 784, output_speed_rpm: 15, load_inertia_kg_m2: 0}
        solver: {name: quasistatic, steps_per_crank_rev: 64}
        parameters: {damping_ratio: 0.05, inertia: spec_reference}
        errors: {cam_eccentricity: {magnitude_um: 5, phase_deg: 90}}
        torsion: {points_per_quarter: 16, output_angle_deg: 0}   # rvmodel torsion only

    The operating load and speed may have either sign (a negative load is carried by the
    back flanks; a negative speed turns the input the other way).
    """

    parameters: ReducerParameters = field(default_factory=ReducerParameters)
    errors: ErrorSet = field(default_factory=ErrorSet)
    operating: OperatingPoint = field(default_factory=OperatingPoint)
    solver: str = "quasistatic"
    solver_options: dict = field(default_factory=dict)
    torsion: TorsionSettings = field(default_factory=TorsionSettings)

    @classmethod
    def from_dict(cls, config: dict | None, where: str = "config") -> "SimulationConfig":
        """Validate ``config`` completely (every key, type, range, and each error's
        magnitude against the geometry it would use up) and build the configuration.
        Raises ValueError naming the dotted field, e.g. ``config.solver.steps_per_crank_rev``.

        >>> SimulationConfig.from_dict({"operating": {"load_torque_n_m": 784}}).operating.load_torque
        784.0
        >>> SimulationConfig.from_dict({"errors": {"cam_eccentricity": {"magnitude_um": 1e6}}})
        Traceback (most recent call last):
        ...
        ValueError: config.errors.cam_eccentricity.magnitude_um: expected < 1500 um (the eccentricity of the cams, 1.5 mm: the cycloid teeth are twice as deep), got 1e+06
        """
        config = mapping(config, where, {"operating", "solver", "parameters", "errors", "torsion"})
        name, options = _solver_options(config.get("solver"), f"{where}.solver")
        parameters = ReducerParameters.from_dict(config.get("parameters"), f"{where}.parameters")
        return cls(parameters=parameters,
                   errors=ErrorSet.from_dict(config.get("errors"), f"{where}.errors", parameters.geometry),
                   operating=OperatingPoint.from_dict(config.get("operating"), f"{where}.operating"),
                   solver=name, solver_options=options,
                   torsion=TorsionSettings.from_dict(config.get("torsion"), f"{where}.torsion"))

    def run(self) -> SolverResult:
        return simulate(self.errors, self.parameters, self.operating, self.solver, **self.solver_options)


#: Integer-valued fields of a simulation config; every other number is a float.
_INTEGER_KEYS = frozenset({"steps_per_crank_rev", "max_iter", "load_ramp_steps", "max_refinements",
                           "min_refinements", "sun_teeth", "planet_teeth", "disc_teeth", "pin_count", "order",
                           "disc", "points_per_quarter", "angles_per_revolution"})


def _solver_options(solver, where: str) -> tuple[str, dict]:
    """The solver's name and its options, each checked (the dynamic solver's by
    :func:`~rvmodel.solvers.dynamic.check_dynamic_options`)."""
    from rvmodel.solvers.dynamic import check_dynamic_options
    solver = dict(mapping(solver, where, {"name", *set().union(*(f.__kwdefaults__ for f in SOLVERS.values()))}))
    name = choice(solver.pop("name", "quasistatic"), f"{where}.name", sorted(SOLVERS))
    own = sorted(SOLVERS[name].__kwdefaults__)
    for key in solver:  # options of the other solver are refused
        if key not in own:
            raise ValueError(f"{where}.{key}: not an option of the {name} solver; expected one of {own}")
    options = {}
    for key, value in solver.items():
        here = f"{where}.{key}"
        if key == "steps_per_crank_rev":
            options[key] = integer(value, here, at_least=4, at_most=100_000)
        elif key in ("max_iter", "load_ramp_steps"):
            options[key] = integer(value, here, at_least=1, at_most=10_000)
        elif key in ("xtol", "ftol"):
            options[key] = number(value, here, above=0.0, below=1.0)
        elif key == "predictor" or (key == "resolution_tolerance_arcsec" and value is None):
            options[key] = value
        elif key in ("max_refinements", "min_refinements"):
            options[key] = integer(value, here, at_least=0, at_most=20)
        else:
            options[key] = number(value, here)
    if name == "dynamic":
        check_dynamic_options(f"{where}.", **{k: v for k, v in options.items()
                                              if k not in ("steps_per_crank_rev", "xtol", "ftol", "max_iter")})
    return name, options


def normalised_config(config: dict) -> dict:
    """A copy of a simulation config mapping with every number a float but the
    integer fields, so that ``784`` and ``784.0`` give the same metadata and hash.

    >>> normalised_config({"operating": {"load_torque_n_m": 784}, "solver": {"steps_per_crank_rev": 64}})
    {'operating': {'load_torque_n_m': 784.0}, 'solver': {'steps_per_crank_rev': 64}}
    """
    def walk(value, key=None):
        if isinstance(value, dict):
            return {k: walk(v, k) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [walk(v, key) for v in value]
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return value
        return int(value) if key in _INTEGER_KEYS else float(value)
    return walk(config)


def load_simulation_config(path: str | Path | None) -> SimulationConfig:
    """Read and validate a YAML config file (or the defaults when ``path`` is None)."""
    if path is None:
        return SimulationConfig()
    return SimulationConfig.from_dict(read_yaml(path, "config"))
