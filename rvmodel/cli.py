"""Command line: ``rvmodel simulate``, ``rvmodel assemble``, ``rvmodel stiffness`` and ``rvmodel torsion``."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from rvmodel.solvers.result import ConvergenceError
from rvmodel.io.validation import integer, mapping, read_yaml

__all__ = ["main", "validate_config"]


def validate_config(data, solver: str | None = None, steps: int | None = None):
    """The command line's whole check of a config mapping (as read from ``--config``)
    with the ``--solver`` and ``--steps`` overrides applied: the validated
    :class:`~rvmodel.simulation.SimulationConfig` and the config as it is recorded in
    the tables' metadata (numbers normalised, :func:`~rvmodel.simulation.normalised_config`).
    Raises ValueError naming the field.

    >>> validate_config({"operating": {"load_torque_n_m": 784}}, steps=16)[1]
    {'operating': {'load_torque_n_m': 784.0}, 'solver': {'steps_per_crank_rev': 16}}
    """
    from rvmodel.simulation import SimulationConfig, normalised_config
    data = dict(mapping(data, "config", {"operating", "solver", "parameters", "errors", "torsion"}))
    if solver is not None:
        given = mapping(data.get("solver"), "config.solver", set(data.get("solver") or {}))
        if given.get("name", "quasistatic") != solver:
            # options of another solver do not carry over
            given = {k: v for k, v in given.items() if k == "steps_per_crank_rev"}
        data["solver"] = {**given, "name": solver}
    if steps is not None:
        steps = integer(steps, "--steps", at_least=4)
        data["solver"] = {**mapping(data.get("solver"), "config.solver", set(data.get("solver") or {})),
                          "steps_per_crank_rev": steps}
    return SimulationConfig.from_dict(data), normalised_config(data)


def _simulation_config(args):
    data = read_yaml(args.config, "--config") if args.config is not None else {}
    return validate_config(data, getattr(args, "solver", None), getattr(args, "steps", None))


def _writable_directory(path) -> Path:
    """Create ``path`` if needed and check that a file can be written in it, before any work."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as error:
        raise ValueError(f"--out: cannot write to {str(path)!r}: {error.strerror or error}") from None
    return path


def _measured_unit(args, config, data):
    """The config with the errors of a measured unit (``--measured DIR --unit ID``)."""
    from rvmodel.io.measured import read_measurements, unit_errors
    from rvmodel.reducer.errors import ErrorSet
    if (args.measured is None) != (args.unit is None):
        raise ValueError("--measured and --unit go together: a directory of measured parts and a unit of its "
                         "assembly table")
    if args.measured is None:
        return config, data
    if data.get("errors"):
        raise ValueError("--config: an errors section and --measured both give the errors; use one")
    errors = unit_errors(read_measurements(args.measured), args.unit)
    config.errors = ErrorSet.from_dict(errors, "--measured", config.parameters.geometry)
    return config, {**data, "errors": errors, "measured": {"dir": str(args.measured), "unit": args.unit}}


def _simulate(args) -> int:
    from rvmodel.io.outputs import write_simulation
    from rvmodel.metrics import te_metrics
    config, data = _measured_unit(args, *_simulation_config(args))
    _writable_directory(args.out)
    result = config.run()
    paths = write_simulation(result, args.out, data)
    metrics = te_metrics(result.te)
    summary = {k: round(v, 6) for k, v in metrics.items() if k.split("_")[1] != "order"}
    if args.measured is not None:
        # a measured unit is accepted on its torsion figures too: its torsion test beside its TE
        torsion, torsion_paths = _run_torsion(config, data, Path(args.out) / "torsion")
        summary.update({k: round(v, 6) for k, v in torsion.items() if isinstance(v, float)})
        paths.update({f"torsion_{k}": v for k, v in torsion_paths.items()})
    print(json.dumps({"solver": result.solver, "steps_per_crank_rev": result.steps_per_crank_rev,
                      "time_steps_per_crank_rev": result.time_steps_per_crank_rev, **summary,
                      "outputs": {k: str(v) for k, v in paths.items()}}, indent=2))
    return 0


def _stiffness(args) -> int:
    from rvmodel.io.outputs import write_stiffness
    from rvmodel.study.stiffness import load_sweep, catalogue_stiffness
    config, data = _simulation_config(args)
    points = integer(args.points, "--points", at_least=2)
    if not config.operating.load_torque > 0:
        raise ValueError("config.operating.load_torque_n_m: the sweep runs from zero to this torque; expected > 0, "
                         f"got {config.operating.load_torque:g}")
    _writable_directory(args.out)
    table = load_sweep(config.parameters, config.operating, np.linspace(0, 1, points), config.errors,
                       steps_per_crank_rev=args.steps or 16)
    rated = config.operating.load_torque
    value = catalogue_stiffness(table, rated)
    paths = write_stiffness(table, args.out, data, value)
    at_rated = table.iloc[-1]
    print(json.dumps({
        "wind_up_at_rated_arcsec": round(float(at_rated["wind_up_arcsec"]), 6),
        "secant_stiffness_at_rated_n_m_per_arcmin": round(float(at_rated["secant_stiffness_n_m_per_arcmin"]), 3),
        "catalogue_stiffness_50_100_pct_n_m_per_arcmin": round(value, 3),
        "outputs": {k: str(v) for k, v in paths.items()}}, indent=2))
    return 0


def _assemble(args) -> int:
    from rvmodel.study.selective import selective_assembly, write_selective
    from rvmodel.io.measured import read_measurements
    from rvmodel.io.tables import scenario_hash
    config, data = _simulation_config(args)
    if data.get("errors"):
        raise ValueError("--config: the measured parts give the errors; leave out the errors section")
    if not args.spec_limit_arcsec > 0:
        raise ValueError(f"--spec-limit-arcsec: expected > 0, got {args.spec_limit_arcsec}")
    measurements = read_measurements(args.measured)
    result = selective_assembly(measurements, config, args.spec_limit_arcsec, metric=args.metric,
                                objective=args.objective, n_random=args.random, seed=args.seed)
    settings = {**data, "measured": {"dir": str(args.measured), "spec_limit_arcsec": args.spec_limit_arcsec,
                                     "metric": args.metric, "objective": args.objective,
                                     "n_random": args.random, "seed": args.seed}}
    paths = write_selective(result, args.out, {"rvmodel.config": settings,
                                               "rvmodel.scenario_hash": scenario_hash(settings),
                                               "rvmodel.seed": args.seed}, args.spec_limit_arcsec)
    table = result.comparison.set_index(["assembly", "evaluated_by"])
    random = result.comparison[result.comparison["assembly"] == "random"]
    random = random[random["evaluated_by"] == "surrogate"]
    print(json.dumps({
        "units": len(result.assembly), "metric": args.metric, "spec_limit_arcsec": args.spec_limit_arcsec,
        "selective_units_in_spec": int(table.loc[("selective", "model"), "units_in_spec"]),
        "selective_worst_arcsec": round(float(table.loc[("selective", "model"), "worst_arcsec"]), 4),
        "as_built_units_in_spec": int(table.loc[("as_built", "model"), "units_in_spec"]),
        "random_units_in_spec_mean": round(float(random["units_in_spec"].mean()), 3),
        "random_worst_arcsec_median": round(float(random["worst_arcsec"].median()), 4),
        "method": result.method, "model_runs": result.model_runs, "surrogate_error_arcsec": round(result.surrogate_error_arcsec, 4),
        "outputs": {k: str(v) for k, v in paths.items()}}, indent=2))
    return 0


def _run_torsion(config, data, out) -> tuple[dict, dict]:
    """The torsion test of ``config`` (its torsion section), written to ``out``: (row, paths)."""
    from rvmodel.io.outputs import write_torsion
    from rvmodel.simulation import torsion_test
    result, rated = torsion_test(config.errors, config.parameters, config.operating, config.torsion)
    return write_torsion(result, rated, out, data)


def _torsion(args) -> int:
    config, data = _simulation_config(args)
    row, paths = _run_torsion(config, data, args.out)
    print(json.dumps({**{k: round(v, 6) if isinstance(v, float) else v for k, v in row.items()},
                      "outputs": {k: str(v) for k, v in paths.items()}}, indent=2))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="rvmodel", description="RV reducer transmission-error model")
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="TE over one output revolution: te.parquet, metrics.parquet, te.png")
    sim.add_argument("--config", help="YAML with operating, solver, parameters, errors sections (default: "
                                      "the RV-80E at rated load, no errors)")
    sim.add_argument("--solver", choices=["quasistatic", "dynamic"], help="overrides the config's solver")
    sim.add_argument("--steps", type=int, help="steps per crank revolution (overrides the config)")
    sim.add_argument("--measured", help="directory of measured part tables (docs/measured.md); with --unit")
    sim.add_argument("--unit", help="unit id of the measured assembly table whose errors to run")
    sim.add_argument("--out", required=True, help="output directory")
    sim.set_defaults(func=_simulate)
    assemble = sub.add_parser("assemble", help="selective assembly of measured lots: which discs, crank shafts "
                                                "and pin sets go together (docs/measured.md)")
    assemble.add_argument("--measured", required=True, help="directory of measured part tables")
    assemble.add_argument("--spec-limit-arcsec", type=float, required=True, help="a unit is within spec at or "
                                                                                   "below this value of --metric")
    assemble.add_argument("--metric", choices=["te_p2p", "te_max_abs"], default="te_p2p")
    assemble.add_argument("--objective", choices=["yield", "worst"], default="yield",
                          help="most units within spec (default) or the least worst unit")
    assemble.add_argument("--random", type=int, default=200, help="random assemblies to compare with")
    assemble.add_argument("--seed", type=int, default=0, help="seed of the random starts and assemblies")
    assemble.add_argument("--config", help="YAML with operating, solver, parameters sections (no errors)")
    assemble.add_argument("--steps", type=int, help="steps per crank revolution (overrides the config)")
    assemble.add_argument("--out", required=True, help="output directory")
    assemble.set_defaults(func=_assemble)
    stiff = sub.add_parser("stiffness", help="wind-up and torsional stiffness from a load sweep, no errors")
    stiff.add_argument("--config", help="YAML as for simulate (its errors section is used if present)")
    stiff.add_argument("--points", type=int, default=11, help="load points from 0 to the rated torque")
    stiff.add_argument("--steps", type=int, help="steps per crank revolution (default 16)")
    stiff.add_argument("--out", required=True, help="output directory")
    stiff.set_defaults(func=_stiffness)
    torsion = sub.add_parser("torsion", help="the catalogue's torsion test, input locked: lost motion, torsional "
                                             "rigidity, hysteresis loss (torsion.parquet, metrics.parquet, "
                                             "torsion.png)")
    torsion.add_argument("--config", help="YAML as for simulate, with an optional torsion section "
                                          "(rated_torque_n_m, points_per_quarter, output_angle_deg, "
                                          "angles_per_revolution)")
    torsion.add_argument("--out", required=True, help="output directory")
    torsion.set_defaults(func=_torsion)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ValueError as error:
        print(f"rvmodel {args.command}: error: {error}", file=sys.stderr)
        return 2
    except ConvergenceError as error:  # the solver's own account, with every attempt in its notes
        notes = "".join(f"\n{note}" for note in getattr(error, "__notes__", ()))
        print(f"rvmodel {args.command}: the solve failed: {error}{notes}", file=sys.stderr)
        return 1
    except (FloatingPointError, np.linalg.LinAlgError) as error:
        print(f"rvmodel {args.command}: the solve failed: {type(error).__name__}: {error}", file=sys.stderr)
        return 1
    except OSError as error:  # a full disk, say: the atomic writes leave no partial file
        where = f" {error.filename}" if error.filename else ""
        print(f"rvmodel {args.command}: cannot write{where}: {error.strerror or error}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
