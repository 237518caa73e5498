"""The Snakemake workflow as the tests run it: the tiny study and its helpers (issue 4).

The workflow runs as a subprocess, exactly as a user runs it
(``snakemake --cores 2 --directory <tmp> --snakefile <repo>/Snakefile
--configfile <config>``), on a tiny study: three error types, 8 steps per
crank revolution, Sobol' N = 8, in a temporary working directory.  Each test
file starts its own snakemake runs (each run is a few dozen processes, most of
their cost Python's start-up), except the uninterrupted run of the tiny study,
which is made once per session and shared (:func:`clean_run`):

* tests/test_workflow.py: what the clean run produced;
* tests/test_workflow_interrupted.py, tests/test_workflow_killed.py: an
  interrupted and a killed run end with the clean run's tables;
* tests/test_workflow_config.py: what fails at parse time, the lint, dry runs.

Each of them runs snakemake in subprocesses; snakemake and its SLURM plugin are
declared dependencies, checked by test_dependencies.py (never skipped).
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SNAKEFILE = REPO / "Snakefile"
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


TABLES = ("design_sobol", "design_montecarlo", "results_sobol", "results_montecarlo", "local",
          "sobol_indices", "sobol_convergence", "linear_vs_sobol", "montecarlo_summary")
PLOTS = ("local_ranking", "sensitivity_curves", "sobol_ranking", "te_distribution")
# the decision analyses' (the tiny scenario has their sections)
DECIDE_TABLES = ("surrogate", "surrogate_sobol", "rare_event", "allocation", "allocation_path",
                 "allocation_surrogate")
DECIDE_PLOTS = ("surrogate_sobol", "allocation_path")

# The tests' config and scenario are the workflow's .test/ ones (also CI's).
TEST_CONFIG = yaml.safe_load((REPO / ".test" / "config" / "config.yaml").read_text())
TINY_SCENARIO = yaml.safe_load((REPO / ".test" / "config" / "scenarios" / "tiny.yaml").read_text())
# Sobol' design: 8 x (3 + 2) = 40 rows -> chunks of 16: 3 chunks; Monte Carlo: 16 rows -> 1 chunk.
CHUNK_SIZE = TEST_CONFIG["chunk_size"]
N_SOBOL_CHUNKS = 3


def tiny_config(root: Path, **changes) -> Path:
    """Write the tiny scenario and a config running it under ``root``; return the config path."""
    scenario = dict(TINY_SCENARIO)
    scenario.update(changes.pop("scenario", {}))
    (root / "scenarios").mkdir(parents=True, exist_ok=True)
    (root / "scenarios" / "tiny.yaml").write_text(yaml.safe_dump(scenario, sort_keys=False))
    config = {**TEST_CONFIG, "scenario_dir": str(root / "scenarios")}
    config.update(changes)
    path = root / "tiny_config.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


#: A guard against a hung run, not a speed limit: the tiny study takes about a minute alone,
#: and many minutes on a machine loaded far beyond its cores.
RUN_TIMEOUT = 900


def snakemake(workdir: Path, *args, configfile: Path | None = None, check: bool = True,
              timeout: float = RUN_TIMEOUT):
    command = [*SNAKEMAKE, "--snakefile", str(SNAKEFILE), "--directory", str(workdir), *args]
    if configfile is not None:  # last: --configfile takes several values
        command += ["--configfile", str(configfile)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=run_env())
    if check and done.returncode != 0:
        raise AssertionError(f"{' '.join(command)} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return done


# One Monte Carlo run of the tiny study fails, as a run that does not converge does: the
# test hook tests/failure_hook is on the PYTHONPATH of every workflow run here (job scripts
# and their workers), so the workflow must finish with that run marked and listed.
FAILED_MC_ROW = 9
FAILURE_HOOK = Path(__file__).parent / "failure_hook"


@functools.cache
def failing_run() -> str:
    """The fingerprint of the tiny study's Monte Carlo row FAILED_MC_ROW (its error set)."""
    import importlib.util

    from rvmodel.study.design import row_error_set, sample_design
    from rvmodel.study.scenario import Scenario

    spec = importlib.util.spec_from_file_location("failure_hook", FAILURE_HOOK / "sitecustomize.py")
    hook = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hook)
    scenario = Scenario.from_dict(TINY_SCENARIO, name="tiny")
    design = sample_design(scenario, "montecarlo")
    inputs = [c for c in design.columns if c != "sample_id"]
    return hook.fingerprint(row_error_set(scenario, dict(zip(inputs, design[inputs].iloc[FAILED_MC_ROW]))))


def run_env() -> dict:
    env = dict(os.environ)
    env.pop("SNAKEMAKE_PROFILE", None)
    env["PYTHONPATH"] = os.pathsep.join([str(FAILURE_HOOK), *filter(None, [env.get("PYTHONPATH")])])
    env["RVMODEL_TEST_FAIL_RUNS"] = failing_run()
    return env


def outputs(workdir: Path, name: str = "tiny") -> dict[str, Path]:
    base = workdir / "results" / name
    files = {table: base / f"{table}.parquet" for table in TABLES}
    files.update({table: base / f"{table}.parquet" for table in DECIDE_TABLES})
    files.update({f"plot_{plot}": base / "plots" / f"{plot}.png" for plot in (*PLOTS, *DECIDE_PLOTS)})
    files["report"] = base / "report.md"
    return files


def expected_schema(table: str, scenario):
    from rvmodel.io import schemas

    name = {"design_sobol": "DESIGN_SCHEMA", "design_montecarlo": "DESIGN_SCHEMA",
            "results_sobol": "RESULTS_SCHEMA", "results_montecarlo": "RESULTS_SCHEMA", "local": "LOCAL_SCHEMA",
            "sobol_indices": "SOBOL_SCHEMA", "sobol_convergence": "CONVERGENCE_SCHEMA",
            "linear_vs_sobol": "LINEAR_VS_SOBOL_SCHEMA", "montecarlo_summary": "MONTE_CARLO_SCHEMA"}[table]
    schema = getattr(schemas, name)
    return schema(scenario) if callable(schema) else schema


def comparable_files(workdir: Path) -> dict[str, bytes]:
    """Every table (chunks included) and the report, by path relative to the results folder."""
    base = workdir / "results" / "tiny"
    files = sorted(base.rglob("*.parquet")) + [base / "report.md", base / "scenario.yaml"]
    return {str(path.relative_to(base)): path.read_bytes() for path in files}


@contextlib.contextmanager
def exclusive(path: Path):
    """An exclusive lock on ``path`` (fcntl.flock) between the session's workers."""
    import fcntl

    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def clean_run(tmp_path_factory):
    """One uninterrupted run of the tiny study: ``(root, config, done, seconds)``.

    Made once per session: the first pytest-xdist worker to ask runs it, holding a
    lock in the folder the workers share (pytest-xdist's recipe for a session
    fixture made once); the others wait for it and read its record.  A failed run
    fails every test that asks for it.
    """
    shared = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        shared = shared.parent
    root = shared / "workflow-clean-run"
    record = shared / "workflow-clean-run.json"
    with exclusive(shared / "workflow-clean-run.lock"):
        if not record.exists():
            shutil.rmtree(root, ignore_errors=True)  # left by a worker that died during the run
            root.mkdir()
            config = tiny_config(root)
            started = time.monotonic()
            done = snakemake(root, "--cores", "2", configfile=config, check=False)
            record.write_text(json.dumps({"args": done.args, "returncode": done.returncode, "stdout": done.stdout,
                                          "stderr": done.stderr, "seconds": time.monotonic() - started}))
    run = json.loads(record.read_text())
    done = subprocess.CompletedProcess(run["args"], run["returncode"], run["stdout"], run["stderr"])
    if done.returncode != 0:
        raise AssertionError(f"{' '.join(done.args)} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return root, root / "tiny_config.yaml", done, run["seconds"]
