"""One model run from plain inputs: the entry point the CLI and the analyses use.

The analyses call :func:`simulate` or :func:`run_metrics` and never reach
inside a solver.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import yaml

from .errors import ErrorSet
from .metrics import te_metrics
from .model import build_model
from .parameters import OperatingPoint, ReducerParameters
from .solvers import ConvergenceError, SolverResult, solve_dynamic, solve_dynamic_batch, solve_quasistatic

__all__ = ["SOLVERS", "simulate", "run_metrics", "run_metrics_batch", "SimulationConfig", "load_simulation_config"]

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
    """

    parameters: ReducerParameters = field(default_factory=ReducerParameters)
    errors: ErrorSet = field(default_factory=ErrorSet)
    operating: OperatingPoint = field(default_factory=OperatingPoint)
    solver: str = "quasistatic"
    solver_options: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, config: dict | None) -> "SimulationConfig":
        config = dict(config or {})
        allowed = {"operating", "solver", "parameters", "errors"}
        unknown = set(config) - allowed
        if unknown:
            raise ValueError(f"config: unknown section(s) {sorted(unknown)}; expected some of {sorted(allowed)}")
        solver = dict(config.get("solver") or {})
        name = solver.pop("name", "quasistatic")
        if name not in SOLVERS:
            raise ValueError(f"config.solver.name: expected one of {sorted(SOLVERS)}, got {name!r}")
        allowed_options = set(SOLVERS[name].__kwdefaults__)
        unknown = set(solver) - allowed_options
        if unknown:
            raise ValueError(f"config.solver: unknown option(s) {sorted(unknown)} for the {name} solver; "
                             f"expected some of {sorted(allowed_options)}")
        return cls(parameters=ReducerParameters.from_dict(config.get("parameters")),
                   errors=ErrorSet.from_dict(config.get("errors")),
                   operating=OperatingPoint.from_dict(config.get("operating")),
                   solver=name, solver_options=solver)

    def run(self) -> SolverResult:
        return simulate(self.errors, self.parameters, self.operating, self.solver, **self.solver_options)


def load_simulation_config(path: str | Path | None) -> SimulationConfig:
    """Read a YAML config file (or the defaults when ``path`` is None)."""
    if path is None:
        return SimulationConfig()
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"config: no such file {str(path)!r}")
    with open(path) as handle:
        data = yaml.safe_load(handle) or {}
    if not isinstance(data, dict):
        raise ValueError(f"config: {path} must hold a mapping at the top level")
    return SimulationConfig.from_dict(data)
