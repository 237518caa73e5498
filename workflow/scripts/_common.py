"""Helpers shared by the rule scripts (imported after the thread caps are set)."""

from __future__ import annotations

import logging
import os
import signal
import sys
from pathlib import Path

# The rvmodel of this checkout (repository root = two levels up), whatever is
# installed in the job's environment (e.g. a conda env of workflow/envs/).
sys.path.insert(1, str(Path(__file__).resolve().parents[2]))

THREAD_LIMITS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def cap_threads() -> None:
    """One BLAS/OpenMP/numba thread per process: parallelism is joblib's."""
    for name in THREAD_LIMITS:
        os.environ[name] = "1"


def start(snakemake) -> logging.Logger:
    """Send this job's stderr (tracebacks included) and logging to its log file, and
    turn SIGTERM (how Snakemake and SLURM cancel a job) into SystemExit, so that an
    atomic write in progress removes its temporary file."""
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    log_path = snakemake.log[0]
    os.makedirs(os.path.dirname(log_path) or ".", exist_ok=True)
    stream = open(log_path, "w", buffering=1)
    sys.stderr = stream
    sys.stdout = stream
    logging.basicConfig(stream=stream, level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s", force=True)
    previous = sys.excepthook

    def report_os_error(kind, error, trace):
        # a full disk or an unwritable folder is the machine's state, not a bug: one line
        # (the atomic writes have removed their temporary file)
        if issubclass(kind, OSError):
            where = f" {error.filename}" if error.filename else ""
            print(f"rule {snakemake.rule}: cannot write{where}: {error.strerror or error}", file=sys.stderr)
        else:
            previous(kind, error, trace)

    sys.excepthook = report_os_error
    logger = logging.getLogger(f"rvmodel.workflow.{snakemake.rule}")
    logger.info("rule %s, wildcards %s, threads %s", snakemake.rule, dict(snakemake.wildcards), snakemake.threads)
    return logger


def load_scenario(path, name):
    """The resolved scenario written by rule resolve_scenario."""
    from rvmodel.study.scenario import Scenario
    from rvmodel.io.validation import read_yaml

    return Scenario.from_dict(read_yaml(path, "scenario"), name=name)


def schema(obj, scenario):
    """A schema constant, or a function of the scenario that returns one."""
    return obj if not callable(obj) else obj(scenario)


def metadata(scenario, kind=None, **extra) -> dict:
    """Provenance stored in every table: rvmodel's table_metadata (scenario name, hash,
    content, seed and size of ``kind``) plus ``extra`` as ``rvmodel.<key>``."""
    from rvmodel.io.schemas import table_metadata

    meta = table_metadata(scenario, kind)
    meta.update({f"rvmodel.{key}": value for key, value in extra.items()})
    return meta


def seed_of(scenario, kind: str) -> int:
    """The scenario's seed of a design kind ('sobol' or 'montecarlo')."""
    return {"sobol": scenario.seed_sobol, "montecarlo": scenario.seed_montecarlo}[kind]
