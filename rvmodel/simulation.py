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

__all__ = ["SOLVERS", "simulate", "run_metrics", "run_metrics_batch", "torsion_test", "torsion_metrics",
           "SimulationConfig", "load_simulation_config", "normalised_config"]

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
                operating: OperatingPoint | None = None, solver: str = "quasistatic",
                acceptance: TorsionSettings | None = None, **options) -> dict:
    """The TE metrics (arcsec and urad) of one run, plus its Newton record and the time
    step it took (``time_steps_per_crank_rev``); with ``acceptance`` (the torsion test's
    settings) also the catalogue's figures of :func:`torsion_metrics` for the same model."""
    metrics = _result_metrics(simulate(errors, parameters, operating, solver, **options))
    if acceptance is not None:
        metrics.update(torsion_metrics(errors, parameters, operating, acceptance))
    return metrics


def run_metrics_batch(error_sets: list[ErrorSet], parameters: ReducerParameters | None = None,
                      operating: OperatingPoint | None = None, solver: str = "quasistatic",
                      acceptance: TorsionSettings | None = None, **options) -> list:
    """:func:`run_metrics` for many error sets: one entry per set, its metrics or the
    :class:`~rvmodel.solvers.ConvergenceError` of its run.  The dynamic solver
    integrates the sets together, in lockstep (:func:`~rvmodel.solvers.solve_dynamic_batch`);
    each set's numbers are the ones :func:`run_metrics` gives it.  With ``acceptance``,
    each set's model also takes the torsion test (:func:`torsion_metrics`, quasi-static
    whatever ``solver``); a set whose test fails to converge gives its ConvergenceError.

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
    outcomes = []
    for model, result in zip(models, results):
        if isinstance(result, ConvergenceError):
            outcomes.append(result)
            continue
        metrics = _result_metrics(result)
        if acceptance is not None:
            try:
                metrics.update(_model_torsion_metrics(model, acceptance))
            except ConvergenceError as error:
                outcomes.append(error)
                continue
        outcomes.append(metrics)
    return outcomes


def torsion_test(errors: ErrorSet | None = None, parameters: ReducerParameters | None = None,
                 operating: OperatingPoint | None = None, settings: TorsionSettings | None = None):
    """The catalogue's torsion test of one reducer: the input locked at each of the settings'
    output angles, the output torque taken 0 -> +T_r -> -T_r -> +T_r
    (:func:`rvmodel.solvers.torsion.torsion_load_path`, T_r from ``settings`` or the
    operating load).  Returns (the :class:`~rvmodel.solvers.torsion.TorsionResult`, T_r in N m).

    >>> result, rated = torsion_test(settings=TorsionSettings(points_per_quarter=2))
    >>> result.torque.size, rated
    (16, 784.0)
    """
    model = build_model(parameters, errors, operating)
    return _model_torsion_test(model, settings if settings is not None else TorsionSettings())


def torsion_metrics(errors: ErrorSet | None = None, parameters: ReducerParameters | None = None,
                    operating: OperatingPoint | None = None, settings: TorsionSettings | None = None) -> dict:
    """The figures of :func:`torsion_test` (:func:`rvmodel.study.torsion.torsion_figures` of the
    curve averaged over the output angles): ``lost_motion_arcmin``,
    ``torsional_rigidity_n_m_per_arcmin``, ``hysteresis_loss_arcmin``.  ``rvmodel torsion``
    writes the same numbers to its metrics.parquet.

    >>> sorted(torsion_metrics(settings=TorsionSettings(points_per_quarter=2)))[0]
    'hysteresis_loss_arcmin'
    """
    model = build_model(parameters, errors, operating)
    return _model_torsion_metrics(model, settings if settings is not None else TorsionSettings())


def _model_torsion_test(model, settings: TorsionSettings):
    from rvmodel.solvers.torsion import solve_torsion, torsion_load_path
    rated = settings.rated_torque(model.operating)
    result = solve_torsion(model, torsion_load_path(rated, settings.points_per_quarter), settings.angles_deg())
    return result, rated


def _model_torsion_metrics(model, settings: TorsionSettings) -> dict:
    from rvmodel.study.torsion import torsion_figures
    result, rated = _model_torsion_test(model, settings)
    return torsion_figures(result.torque, result.mean_twist, rated)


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
