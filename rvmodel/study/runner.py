"""Running the model over many error sets, in parallel and in a deterministic order.

Every evaluation of a design is an independent run of
:func:`rvmodel.run_metrics` at the scenario's operating point and solver
resolution, so they are spread over ``n_jobs`` worker processes with joblib
(backend ``loky``).  Results come back in the order of the inputs whatever
the number of workers, and each run is a pure function of its error set, so
``n_jobs`` never changes a number.

Threads.  Each worker runs one model at a time; letting BLAS or numba start
threads of their own inside each worker would oversubscribe the cores.  The
workers are therefore started with ``inner_max_num_threads=1``, which sets
``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS``,
``NUMBA_NUM_THREADS`` etc. to 1 before they import anything.

Lockstep.  With the dynamic solver, the error sets go to the workers in chunks
of ``LANES`` (in input order, whatever ``n_jobs``), each integrated in lockstep
on SIMD lanes (:func:`rvmodel.solvers.solve_dynamic_batch`); a set's numbers
do not depend on the sets in its chunk.

Batching.  A quasi-static run costs about 0.4 ms per step per crank revolution
(S = 64: about 25 ms); sending tasks one by one would cost a round trip each
at small S.  Tasks are sent in batches of about 0.2 s of work, but small
enough that every worker gets several batches (load balance at the end).

A failed run.  A run that fails to converge (or raises a FloatingPointError or
LinAlgError) gives NaN metrics, a RUN_RECORD of -1 and its message in the
``failure_message`` column (empty for a run that converged), with a warning,
so one bad corner of a large design does not discard the rest.  The analyses
handle the failed rows explicitly (:func:`failed_runs` finds them; how each
analysis treats them is in docs/analyses.md) and the report lists them.

Example
-------
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> from rvmodel.study.catalogue import pattern_error_set
>>> scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "solver": {"steps_per_crank_rev": 8}})
>>> table = evaluate_error_sets([pattern_error_set("carrier_hole", e) for e in (1.0, 2.0)], scenario)
>>> list(table.columns[:3]), len(table)
(['sample_id', 'te_max_abs_arcsec', 'te_p2p_arcsec'], 2)
"""

from __future__ import annotations

import math
import numbers
import warnings

import numpy as np
import pandas as pd

from rvmodel.reducer.errors import ErrorSet

__all__ = ["ACCEPTANCE_ANALYSED", "ACCEPTANCE_METRICS", "FAILURE_MESSAGE", "LIMIT_METRICS", "RESULT_METRICS",
           "RUN_RECORD", "TE_ANALYSED", "analysed_metrics", "result_metrics", "evaluate_design", "evaluate_error_sets",
           "failed_runs"]

#: Metric columns of a results table, in order (RUN_RECORD follows).
RESULT_METRICS = ("te_max_abs_arcsec", "te_p2p_arcsec", "te_mean_arcsec", "te_rms_arcsec",
                  "te_max_abs_urad", "te_p2p_urad", "te_mean_urad", "te_rms_urad")
#: The catalogue's acceptance figures a run adds when its scenario has an ``acceptance``
#: section: one torsion test per error set (:func:`rvmodel.simulation.torsion_metrics`).
#: The hysteresis loss is left out: without friction it is zero (docs/model.md).
ACCEPTANCE_METRICS = ("lost_motion_arcmin", "torsional_rigidity_n_m_per_arcmin")
#: Metric columns a scenario's ``limits`` may name: the runs' metrics and the acceptance
#: metrics.  The one list the scenario checks a limit against.
LIMIT_METRICS = RESULT_METRICS + ACCEPTANCE_METRICS
#: The metrics the analyses study (local slopes, Sobol' indices, rankings), by name, with
#: the results column each is read from; the acceptance ones where the runs have them.
TE_ANALYSED = {"te_max_abs": "te_max_abs_arcsec", "te_p2p": "te_p2p_arcsec"}
ACCEPTANCE_ANALYSED = {"lost_motion": "lost_motion_arcmin", "torsional_rigidity": "torsional_rigidity_n_m_per_arcmin"}
#: How each run went (integers, -1 for a failed run): the most Newton iterations of a
#: step, and the time steps per crank revolution the solver took (the dynamic solver
#: refines where its resolution check asks).
RUN_RECORD = ("newton_iterations_max", "time_steps_per_crank_rev")
#: The string column, after RUN_RECORD, of why a run failed ("" for a run that converged).
FAILURE_MESSAGE = "failure_message"

_SECONDS_PER_STEP = 4e-4   # measured cost of one quasi-static run per step per crank revolution
_TARGET_BATCH_SECONDS = 0.2


# errors a run can raise outside the solver's own checks (which raise ConvergenceError)
_RUN_ERRORS = (FloatingPointError, np.linalg.LinAlgError)


def result_metrics(scenario) -> tuple[str, ...]:
    """The metric columns of the scenario's results table: :data:`RESULT_METRICS`, then
    :data:`ACCEPTANCE_METRICS` when it has an ``acceptance`` section."""
    return RESULT_METRICS + (ACCEPTANCE_METRICS if scenario.acceptance is not None else ())


def analysed_metrics(scenario) -> dict[str, str]:
    """The metrics the analyses of the scenario study, name -> results column:
    :data:`TE_ANALYSED`, then :data:`ACCEPTANCE_ANALYSED` when it has an ``acceptance`` section."""
    return TE_ANALYSED | (ACCEPTANCE_ANALYSED if scenario.acceptance is not None else {})


def _chunk_outcomes(error_sets: list[ErrorSet], kwargs: dict) -> list:
    """run_metrics_batch on a chunk, with a FloatingPointError or LinAlgError raised outside
    the solver's own checks kept to the set that raised it: the chunk's sets are then run
    again one by one (each set's numbers are the same in a batch of one as in any batch)."""
    from rvmodel.simulation import run_metrics_batch
    try:
        return run_metrics_batch(error_sets, **kwargs)
    except _RUN_ERRORS as error:
        if len(error_sets) == 1:
            return [error]
        return [_chunk_outcomes([errors], kwargs)[0] for errors in error_sets]


def _run_chunk(error_sets: list[ErrorSet], kwargs: dict, metrics: tuple[str, ...] = RESULT_METRICS) -> list[tuple]:
    """The model runs of a chunk of error sets (in a worker): per set, the values of
    ``metrics`` and the run record, and the failure's message (None if none)."""
    from rvmodel.solvers import ConvergenceError
    outcomes = _chunk_outcomes(error_sets, kwargs)
    rows = []
    for outcome in outcomes:
        if isinstance(outcome, (ConvergenceError, *_RUN_ERRORS)):
            rows.append(((math.nan,) * len(metrics) + (-1,) * len(RUN_RECORD),
                         f"{type(outcome).__name__}: {outcome}"))
        else:
            rows.append((tuple(float(outcome[name]) for name in metrics)
                         + tuple(int(outcome[name]) for name in RUN_RECORD), None))
    return rows


def _chunk_size(kwargs: dict) -> int:
    """Error sets per task: the dynamic solver integrates LANES sets in lockstep."""
    if kwargs.get("solver") == "dynamic":
        from rvmodel.numerics.lanes import LANES
        return LANES
    return 1


def _check_n_jobs(n_jobs) -> int:
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, numbers.Integral) or n_jobs < 1:
        raise ValueError(f"n_jobs: expected an integer >= 1 (a worker count; -1 and 0 are refused), got {n_jobs!r}")
    return int(n_jobs)


def _batch_size(n_tasks: int, n_jobs: int, steps: int) -> int:
    by_cost = max(1, round(_TARGET_BATCH_SECONDS / (_SECONDS_PER_STEP * steps)))
    by_balance = max(1, n_tasks // (4 * n_jobs))
    return int(min(by_cost, by_balance))


def evaluate_error_sets(error_sets: list[ErrorSet], scenario, n_jobs: int = 1, progress: bool = False,
                        simulation_kwargs: dict | None = None) -> pd.DataFrame:
    """Run the model once per error set: ``sample_id`` (0..n-1, the list order) and the metrics
    (:func:`result_metrics`: with the scenario's ``acceptance`` section, each set also takes
    the torsion test, whose figures are those of ``rvmodel torsion`` for the same set).

    ``simulation_kwargs`` (default ``scenario.simulation_kwargs()``) are passed to
    :func:`rvmodel.run_metrics`."""
    n_jobs = _check_n_jobs(n_jobs)
    error_sets = list(error_sets)
    for index, errors in enumerate(error_sets):
        if not isinstance(errors, ErrorSet):
            raise ValueError(f"error_sets[{index}]: expected an ErrorSet, got {type(errors).__name__}")
    kwargs = scenario.simulation_kwargs() if simulation_kwargs is None else simulation_kwargs
    metrics = RESULT_METRICS + (ACCEPTANCE_METRICS if kwargs.get("acceptance") is not None else ())

    # chunks in input order, whatever n_jobs: a run's numbers never depend on the workers
    size = _chunk_size(kwargs)
    chunks = [error_sets[k:k + size] for k in range(0, len(error_sets), size)]
    if n_jobs == 1:
        outputs = (_run_chunk(chunk, kwargs, metrics) for chunk in chunks)
        outputs = list(_with_progress(outputs, len(chunks), progress, size))
    else:
        from joblib import Parallel, delayed, parallel_config
        batch = _batch_size(len(chunks), n_jobs, kwargs["steps_per_crank_rev"] * size)
        with parallel_config(backend="loky", inner_max_num_threads=1):
            parallel = Parallel(n_jobs=n_jobs, batch_size=batch, return_as="generator")
            outputs = parallel(delayed(_run_chunk)(chunk, kwargs, metrics) for chunk in chunks)
            outputs = list(_with_progress(outputs, len(chunks), progress, size))
    outputs = [row for chunk in outputs for row in chunk]

    failures = [(i, message) for i, (_, message) in enumerate(outputs) if message is not None]
    if failures:
        warnings.warn(f"{len(failures)} of {len(outputs)} model runs failed (NaN metrics), first: "
                      f"sample {failures[0][0]}: {failures[0][1]}", RuntimeWarning, stacklevel=2)
    values = [row for row, _ in outputs]
    table = pd.DataFrame(values, columns=list(metrics) + list(RUN_RECORD))
    table = table.astype({name: "float64" for name in metrics} | {name: "int64" for name in RUN_RECORD})
    table.insert(0, "sample_id", np.arange(len(table), dtype=np.int64))
    table[FAILURE_MESSAGE] = [message or "" for _, message in outputs]
    return table


def failed_runs(results: pd.DataFrame) -> np.ndarray:
    """Boolean mask of the failed rows of a results table (a RUN_RECORD of -1).

    >>> failed_runs(pd.DataFrame({"newton_iterations_max": [4, -1], "time_steps_per_crank_rev": [8, -1]}))
    array([False,  True])
    """
    missing = [name for name in RUN_RECORD if name not in results.columns]
    if missing:
        raise ValueError(f"results: missing run-record columns {missing} (a table of evaluate_design)")
    return results["newton_iterations_max"].to_numpy() < 0


def _with_progress(iterable, total: int, progress: bool, size: int = 1):
    if not progress:
        return iterable
    from tqdm.auto import tqdm
    unit = "run" if size == 1 else f"batch of {size}"
    return tqdm(iterable, total=total, desc="model runs", unit=unit, smoothing=0.05)


def evaluate_design(scenario, design: pd.DataFrame, n_jobs: int = 1, progress: bool = False) -> pd.DataFrame:
    """Run the model on every row of a design (:func:`~rvmodel.study.design.sample_design`).

    Returns the results table: the design's ``sample_id`` and the metrics.
    """
    from rvmodel.study.design import row_error_set
    if not isinstance(design, pd.DataFrame) or "sample_id" not in design.columns:
        raise ValueError("design: expected a DataFrame with a sample_id column (from sample_design)")
    inputs = [c for c in design.columns if c != "sample_id"]
    error_sets = [row_error_set(scenario, dict(zip(inputs, row))) for row in design[inputs].itertuples(index=False)]
    table = evaluate_error_sets(error_sets, scenario, n_jobs=n_jobs, progress=progress)
    table["sample_id"] = design["sample_id"].to_numpy(dtype=np.int64)
    return table
