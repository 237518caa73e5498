# Config loading and validation, scenario resolution, path helpers.
#
# Everything here runs at parse time, so a bad config or scenario stops the
# workflow before any job starts, with the offending field named.

import copy
import math
import os
import re
import sys
from pathlib import Path

from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

# One level of parallelism only: joblib inside the jobs, n_jobs = threads.
# The variables are inherited by every job process (and re-set when a cluster
# job re-parses this file); the scripts set them again before importing numpy.
THREAD_LIMITS = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
}
os.environ.update(THREAD_LIMITS)


def _field_error(error, what):
    """Name the offending field first ('config.threads.simulate: ...'), keeping
    jsonschema's full report below."""
    cause = error.__cause__ or error.__context__
    if not hasattr(cause, "absolute_path"):
        return error
    field = ".".join([what, *map(str, cause.absolute_path)])
    return WorkflowError(f"{field}: {cause.message}\n\n{error}")


try:
    validate(config, "../schemas/config.schema.yaml")
except WorkflowError as error:
    raise _field_error(error, "config")

KINDS = ("sobol", "montecarlo")
RESULTS = config["results_dir"]
LOGS = config["logs_dir"]
CHUNK_SIZE = config["chunk_size"]


def _repo_root():
    base = Path(workflow.basedir)
    return base if (base / "workflow" / "rules").is_dir() else base.parent


# Parse-time validation imports rvmodel: use this checkout's.
if str(_repo_root()) not in sys.path:
    sys.path.insert(1, str(_repo_root()))


def scenario_file(name):
    """<scenario_dir>/<name>.yaml, relative to the working directory if that
    folder exists there, else to the repository root."""
    folder = Path(config["scenario_dir"])
    if not folder.is_absolute() and not folder.is_dir():
        folder = _repo_root() / folder
    return folder / f"{name}.yaml"


def deep_merge(base, override):
    """base updated by override, mappings merged key by key (copies, no aliasing)."""
    merged = copy.deepcopy(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


# sections that run only where a scenario file has them: the overrides size them, never create them
OPTIONAL_SECTIONS = ("surrogate", "rare_event", "allocation", "acceptance")


def _load_scenarios():
    from rvmodel.study.scenario import Scenario
    from rvmodel.io.validation import read_yaml

    scenarios = {}
    for name in config["scenarios"]:
        path = scenario_file(name)
        where = f"scenario {name!r} ({path})"
        if not path.is_file():
            raise WorkflowError(
                f"scenarios: no scenario file for {name!r}: {path} does not exist "
                f"(scenario_dir is {config['scenario_dir']!r})"
            )
        try:
            data = read_yaml(path, "scenario")  # names the line and column of a syntax error
        except ValueError as error:
            raise WorkflowError(str(error))
        # the decision sections run only where a scenario file has them: the overrides
        # (their sizes) do not create them elsewhere
        overrides = {
            key: value
            for key, value in config["scenario_overrides"].items()
            if key not in OPTIONAL_SECTIONS or key in data
        }
        data = deep_merge(data, overrides)
        try:
            validate(data, "../schemas/scenario.schema.yaml", set_default=False)
        except WorkflowError as error:
            raise WorkflowError(f"Error validating {where} (after scenario_overrides):\n{_field_error(error, 'scenario')}")
        try:
            scenarios[name] = Scenario.from_dict(data, name=name)
        except ValueError as error:
            raise WorkflowError(f"Error validating {where} (after scenario_overrides): {error}")
    return scenarios


SCENARIOS = _load_scenarios()


def _check_writable(key):
    """config[key] must be (or be creatable as) a writable folder: checked at parse time,
    without creating it, so that no job starts only to fail on its first write."""
    path = Path(config[key]).absolute()
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir():
        raise WorkflowError(f"config.{key}: cannot write to {str(path)!r}: {existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise WorkflowError(f"config.{key}: cannot write to {str(path)!r}: {existing} is not writable")


_check_writable("results_dir")
_check_writable("logs_dir")


# The figures of a scenario, each with the tables it is drawn from (rule plot).
PLOT_INPUTS = {
    "local_ranking": {"local": "local.parquet"},
    "sensitivity_curves": {"local": "local.parquet"},
    "sobol_ranking": {"indices": "sobol_indices.parquet"},
    "te_distribution": {"scenario": "scenario.yaml", "results": "results_montecarlo.parquet"},
    # where the scenario has the decision sections (decide_files)
    "surrogate_sobol": {"sobol": "surrogate_sobol.parquet"},
    "allocation_path": {"scenario": "scenario.yaml", "path": "allocation_path.parquet"},
    # where the scenario has an acceptance section (acceptance_files)
    "acceptance_distribution": {"scenario": "scenario.yaml", "results": "results_montecarlo.parquet"},
}
# the figures of every scenario
PLOTS = ("local_ranking", "sensitivity_curves", "sobol_ranking", "te_distribution")


def plot_inputs(wildcards):
    """The input files of one figure, by name."""
    return {name: f"{RESULTS}/{wildcards.scenario}/{file}" for name, file in PLOT_INPUTS[wildcards.plot].items()}


wildcard_constraints:
    scenario="|".join(re.escape(name) for name in SCENARIOS),
    kind="|".join(KINDS),
    chunk=r"\d{4}",
    plot="|".join(PLOT_INPUTS),


def design_rows(name, kind):
    """Number of rows (model runs) of a scenario's design, known at parse time
    so that the chunk jobs appear in a dry run (gather checks it against the
    design actually sampled)."""
    scenario = SCENARIOS[name]
    if kind == "montecarlo":
        return int(scenario.n_montecarlo)
    from rvmodel.study.design import design_problem

    problem = design_problem(scenario)
    groups = problem.get("groups")
    n_inputs = len(set(groups)) if groups else int(problem["num_vars"])
    per_base = 2 * n_inputs + 2 if scenario.sobol.second_order else n_inputs + 2
    return int(scenario.sobol.n_base) * per_base


def n_chunks(name, kind):
    return max(1, math.ceil(design_rows(name, kind) / CHUNK_SIZE))


def chunk_files(wildcards):
    return [
        f"{RESULTS}/{wildcards.scenario}/chunks/{wildcards.kind}/chunk_{index:04d}.parquet"
        for index in range(n_chunks(wildcards.scenario, wildcards.kind))
    ]


def scenario_dict(wildcards):
    return SCENARIOS[wildcards.scenario].to_dict()


TABLES = (
    "design_sobol",
    "design_montecarlo",
    "results_sobol",
    "results_montecarlo",
    "local",
    "sobol_indices",
    "sobol_convergence",
    "linear_vs_sobol",
    "montecarlo_summary",
    "montecarlo_yield",
)


def decide_files(name):
    """The decision analyses' tables and plots of a scenario (rules/decide.smk), by report
    input name, for the sections its file has."""
    scenario, base = SCENARIOS[name], f"{RESULTS}/{name}"
    files = {}
    if scenario.surrogate is not None:
        files |= {"surrogate": f"{base}/surrogate.parquet", "surrogate_sobol": f"{base}/surrogate_sobol.parquet",
                  "plot_surrogate_sobol": f"{base}/plots/surrogate_sobol.png"}
    if scenario.rare_event is not None:
        files["rare_event"] = f"{base}/rare_event.parquet"
    if scenario.allocation is not None:
        files |= {"allocation": f"{base}/allocation.parquet",
                  "plot_allocation_path": f"{base}/plots/allocation_path.png"}
    return files


def acceptance_files(name):
    """The acceptance figures' Monte Carlo table and plot of a scenario with an acceptance
    section (its runs take the torsion test), by report input name."""
    if SCENARIOS[name].acceptance is None:
        return {}
    base = f"{RESULTS}/{name}"
    return {"acceptance_summary": f"{base}/montecarlo_acceptance.parquet",
            "plot_acceptance_distribution": f"{base}/plots/acceptance_distribution.png"}


def decide_inputs(wildcards):
    """The report's optional inputs: the decision analyses' and the acceptance figures'."""
    return decide_files(wildcards.scenario) | acceptance_files(wildcards.scenario)


def scenario_outputs(name):
    return (
        [f"{RESULTS}/{name}/{table}.parquet" for table in TABLES]
        + [f"{RESULTS}/{name}/plots/{plot}.png" for plot in PLOTS]
        + list(decide_files(name).values())
        + list(acceptance_files(name).values())
        + [f"{RESULTS}/{name}/report.md"]
    )


def readings_outputs():
    """The tables of rule source_readings, for the scenarios that ask for them (compare_readings)."""
    return [f"{RESULTS}/{name}/{stem}" for name, scenario in SCENARIOS.items()
            if scenario.compare_readings_um is not None
            for stem in ("readings.parquet", "readings_closest.parquet", "readings.md")]


def all_outputs():
    return [path for name in SCENARIOS for path in scenario_outputs(name)] + readings_outputs()


# Measured units (rules/measured.smk), on when config has a measured section.
MEASURED = config.get("measured")


def _measured_setup():
    """The data set's directory and simulation config, both validated at parse time, so a
    bad table stops the workflow before any job (file, row and column named)."""
    from rvmodel.io.measured import read_measurements
    from rvmodel.simulation import SimulationConfig

    folder = Path(MEASURED["dir"])
    if not folder.is_absolute() and not folder.is_dir():
        folder = _repo_root() / folder
    try:
        read_measurements(folder)
        SimulationConfig.from_dict(MEASURED.get("simulation"))
    except ValueError as error:
        raise WorkflowError(f"config.measured: {error}")
    return folder


def measured_outputs():
    if not MEASURED:
        return []
    folder = f"{RESULTS}/measured"
    return [f"{folder}/units.parquet"] + [
        f"{folder}/assemble/{name}"
        for name in ("assembly.csv", "selective_units.parquet", "assembly_comparison.parquet",
                     "assembly_comparison.png")
    ]
