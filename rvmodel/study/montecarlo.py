"""Monte Carlo tolerance result: the spread of the TE metrics over a population of reducers.

From the results of a plain random draw of the scenario's errors
(:func:`~rvmodel.study.design.sample_design` (scenario, 'montecarlo'),
never the Saltelli cross rows, which are not a random sample), per metric
(``te_max_abs``, ``te_p2p``, arcsec): mean, standard deviation, the 0.135 %,
50 % and 99.865 % percentiles (the non-parametric mean -+ 3 sigma), and
against the upper spec limit ``scenario.spec_limit_arcsec`` the yield, the
empirical and normal-fit ppm out of spec and ``Cpk = (USL - mean) / (3 sd)``
(:func:`rvmodel.methods.tolerance.tolerance_summary`).  A metric's row is
judged (column ``spec_metric``) when the scenario sets an upper limit on its
column (:attr:`~rvmodel.study.scenario.Scenario.limits`); the other
metric's row has its spread but NaN limit, yield, ppm and Cpk, since a limit
set for the peak-to-peak means nothing for max |TE|, which contains the wind-up.

:func:`acceptance_summary` gives the same spread (mean, standard deviation,
percentiles) of the acceptance metrics where the runs have them (a scenario
with an ``acceptance`` section): ``lost_motion_arcmin`` and
``torsional_rigidity_n_m_per_arcmin``, each in its own unit; their limits are
judged by :func:`limit_yields`.

:func:`limit_yields` gives, for every limit of the scenario (any metric
column, lower and/or upper) and for all of them jointly (row ``all``), the
yield with its exact binomial interval, the ppm out of spec with its
interval, and Cpk with its interval (:func:`rvmodel.methods.tolerance.limit_yield`).

Failed runs.  A run that failed (:mod:`~rvmodel.study.runner`: NaN metrics, a
run record of -1) has no metric value, but it is a unit of the population:
it is counted in ``n_failed_runs`` and as *out of spec* in the yield and the
empirical ppm (of every limit and of the joint row), so a failure never raises
the yield.  The spread (mean, standard deviation, percentiles), the normal-fit
ppm and Cpk are those of the ``n_samples - n_failed_runs`` runs that converged
(NaN if fewer than two did).  ``n_samples`` counts every run.

Beside it, the designer's linear stacks from the local sensitivities
(when a local table with nominal-set rows is given): the metric at the
nominal set plus

* worst case: ``sum_i |S_i| t_i``, ``t_i`` the tolerance half-width of type i
  about its nominal (:attr:`~rvmodel.study.scenario.Distribution.half_width_um`);
* RSS: ``3 sqrt(sum_i (S_i sigma_i)**2)``, ``sigma_i`` the standard deviation
  of type i's distribution (the +3 sigma point of the linearised metric).

``S_i`` are the nominal-set sensitivities (``'nominal:<type>'`` rows of
:func:`~rvmodel.study.local.local_sensitivity`), i.e. of each type's pattern
at the nominal set; without such rows the stack columns are NaN.  For
unit-mode types the pattern sensitivity is a proxy, so the stacks are the
source's (pattern) view beside the population's.

Reference: Montgomery (2013), Introduction to Statistical Quality Control,
7th ed., section 8.3; Fortini (1967), Dimensioning for Interchangeable
Manufacture (worst-case and RSS stacks).

Example
-------
>>> import pandas as pd
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> scenario = Scenario.from_dict(EXAMPLE_SCENARIO)        # spec limit 150 arcsec
>>> results = pd.DataFrame({"te_max_abs_arcsec": [140.0, 145.0, 155.0, 130.0],
...                         "te_p2p_arcsec": [20.0, 25.0, 30.0, 15.0]})
>>> summary = monte_carlo_summary(scenario, results)
>>> summary.loc[0, "metric"], float(summary.loc[0, "yield_pct"])
('te_max_abs', 75.0)
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from rvmodel.study.local import NOMINAL_PREFIX
from rvmodel.study.runner import RUN_RECORD, TE_ANALYSED, analysed_metrics, failed_runs
from rvmodel.methods.tolerance import limit_yield, rss_stack, tolerance_summary, worst_case_stack

__all__ = ["ACCEPTANCE_SUMMARY_COLUMNS", "LIMIT_YIELD_COLUMNS", "MONTE_CARLO_COLUMNS", "JOINT", "acceptance_summary",
           "conforming", "limit_yields", "monte_carlo_summary"]

METRICS = ("te_max_abs", "te_p2p")
MONTE_CARLO_COLUMNS = ["metric", "spec_metric", "n_samples", "n_failed_runs", "mean_arcsec", "std_arcsec", "p0_135_arcsec",
                       "p50_arcsec", "p99_865_arcsec", "spec_limit_arcsec", "yield_pct", "out_of_spec_ppm",
                       "out_of_spec_normal_ppm", "cpk", "nominal_arcsec", "worst_case_arcsec", "rss_arcsec"]
#: Columns of :func:`acceptance_summary`: the figures are in the unit that the ``metric``
#: column's name ends in (``lost_motion_arcmin``: arcmin).
ACCEPTANCE_SUMMARY_COLUMNS = ["metric", "n_samples", "n_failed_runs", "mean", "std", "p0_135", "p50", "p99_865"]
#: Columns of :func:`limit_yields`; ``lower_limit`` and ``upper_limit`` are in the unit
#: that the ``metric`` column's name ends in (NaN: no such side).
LIMIT_YIELD_COLUMNS = ["metric", "lower_limit", "upper_limit", "n_samples", "n_failed_runs", "n_out_of_spec",
                       "yield_pct",
                       "yield_low_pct", "yield_high_pct", "out_of_spec_ppm", "out_of_spec_low_ppm", "out_of_spec_high_ppm", "cpk",
                       "cpk_low", "cpk_high"]
#: The ``metric`` of the joint row: every limit met at once.
JOINT = "all"


def _stacks(scenario, local_table: pd.DataFrame | None, metric: str) -> tuple[float, float, float]:
    """(metric at the nominal set, worst-case stack, RSS stack), arcsec; NaN without nominal rows."""
    if local_table is None:
        return math.nan, math.nan, math.nan
    types = list(scenario.error_types)
    rows = local_table.set_index("error_type")
    wanted = [NOMINAL_PREFIX + t for t in types]
    if not all(w in rows.index for w in wanted):
        return math.nan, math.nan, math.nan
    slopes = rows.loc[wanted, f"s_{metric}_arcsec_per_um"].to_numpy(dtype=float)
    nominal = float(rows.loc[wanted[0], f"{metric}_arcsec"])
    distributions = [scenario.error_types[t].distribution for t in types]
    half_widths = np.array([d.half_width_um for d in distributions])
    stds = np.array([d.std_um for d in distributions])
    worst = worst_case_stack(slopes, half_widths, nominal=nominal)
    # tolerances = 3 sigma with tolerance_sigmas = 3: each type with its own distribution's sigma
    rss = rss_stack(slopes, 3.0 * stds, nominal=nominal, tolerance_sigmas=3.0, result_sigmas=3.0)
    return nominal, worst, rss


def monte_carlo_summary(scenario, results: pd.DataFrame, local_table: pd.DataFrame | None = None) -> pd.DataFrame:
    """One row per metric (``te_max_abs``, ``te_p2p``): the statistics above (columns
    :data:`MONTE_CARLO_COLUMNS`); failed runs out of spec, left out of the spread."""
    rows = []
    for metric in METRICS:
        column = f"{metric}_arcsec"
        values, failed = _column_and_failures(results, column)
        samples = values[~failed]
        limit = scenario.limits.get(column)
        judged = limit is not None and limit.upper is not None
        nominal, worst, rss = _stacks(scenario, local_table, metric)
        row = dict.fromkeys(MONTE_CARLO_COLUMNS, math.nan)
        row |= {"metric": metric, "spec_metric": judged, "n_samples": values.size, "n_failed_runs": int(failed.sum()),
                "nominal_arcsec": nominal, "worst_case_arcsec": worst, "rss_arcsec": rss}
        if samples.size >= 2:
            summary = tolerance_summary(samples, usl=limit.upper if judged else float(np.max(samples)))
            row |= {"mean_arcsec": summary.mean, "std_arcsec": summary.std, "p0_135_arcsec": summary.p0_135,
                    "p50_arcsec": summary.p50, "p99_865_arcsec": summary.p99_865}
            if judged:
                row |= {"out_of_spec_normal_ppm": summary.ppm_out_of_spec_normal, "cpk": summary.cpk}
        if judged:
            in_spec = int(np.sum(samples <= limit.upper))       # a failed run is out of spec
            row |= {"spec_limit_arcsec": limit.upper, "yield_pct": 100.0 * in_spec / values.size,
                    "out_of_spec_ppm": 1e6 * (values.size - in_spec) / values.size}
        rows.append(row)
    return pd.DataFrame(rows, columns=MONTE_CARLO_COLUMNS).astype({"n_samples": "int64", "n_failed_runs": "int64",
                                                                   "spec_metric": "bool"})


def acceptance_summary(scenario, results: pd.DataFrame) -> pd.DataFrame:
    """One row per acceptance metric of the scenario (none without an ``acceptance``
    section): the Monte Carlo spread of the runs that did not fail, in the metric's unit
    (columns :data:`ACCEPTANCE_SUMMARY_COLUMNS`; NaN with fewer than two).

    >>> import pandas as pd
    >>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
    >>> scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "acceptance": {}})
    >>> results = pd.DataFrame({"lost_motion_arcmin": [0.5, 0.75, 1.0],
    ...                         "torsional_rigidity_n_m_per_arcmin": [450.0, 440.0, 430.0]})
    >>> acceptance_summary(scenario, results)[["metric", "mean"]].values.tolist()
    [['lost_motion_arcmin', 0.75], ['torsional_rigidity_n_m_per_arcmin', 440.0]]
    """
    rows = []
    for column in analysed_metrics(scenario).values():
        if column in TE_ANALYSED.values():
            continue
        values, failed = _column_and_failures(results, column)
        samples = values[~failed]
        row = dict.fromkeys(ACCEPTANCE_SUMMARY_COLUMNS, math.nan)
        row |= {"metric": column, "n_samples": values.size, "n_failed_runs": int(failed.sum())}
        if samples.size >= 2:
            spread = tolerance_summary(samples, usl=float(np.max(samples)))
            row |= {"mean": spread.mean, "std": spread.std, "p0_135": spread.p0_135, "p50": spread.p50,
                    "p99_865": spread.p99_865}
        rows.append(row)
    return pd.DataFrame(rows, columns=ACCEPTANCE_SUMMARY_COLUMNS).astype(
        {c: "float64" for c in ACCEPTANCE_SUMMARY_COLUMNS[3:]} | {"n_samples": "int64", "n_failed_runs": "int64",
                                                                 "metric": "object"})


def _column_and_failures(results: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray]:
    """A metric column's values and which runs failed: a run record of -1 (when the table
    has one) or a missing value, never a number taken for NaN."""
    if column not in results.columns:
        raise ValueError(f"results: missing column {column!r}")
    values = results[column].to_numpy(dtype=float)
    failed = ~np.isfinite(values)
    if all(name in results.columns for name in RUN_RECORD):
        failed |= failed_runs(results)
    if values.size == 0:
        raise ValueError(f"results.{column}: no runs")
    return values, failed


def conforming(limits, results: pd.DataFrame) -> np.ndarray:
    """Boolean matrix (runs x limits): does each run meet each limit (a dict of
    :class:`~rvmodel.study.scenario.Limit`, in its order); a failed run meets none."""
    columns = []
    for limit in limits.values():
        values, failed = _column_and_failures(results, limit.metric)
        ok = ~failed
        if limit.upper is not None:
            ok &= values <= limit.upper
        if limit.lower is not None:
            ok &= values >= limit.lower
        columns.append(ok)
    return np.column_stack(columns)


def limit_yields(scenario, results: pd.DataFrame, conf_level: float = 0.95) -> pd.DataFrame:
    """Yield, ppm and Cpk with intervals for each limit of the scenario, and jointly (columns
    :data:`LIMIT_YIELD_COLUMNS`; the last row, metric ``all``, is the joint yield)."""
    limits = scenario.limits
    ok = conforming(limits, results)
    rows = []
    for j, limit in enumerate(limits.values()):
        values, failed = _column_and_failures(results, limit.metric)
        # yield and ppm over every run (a failed one out of spec); Cpk of the converged runs
        y = limit_yield(None, conforming=ok[:, j], conf_level=conf_level)
        if (~failed).sum() >= 2:
            capability = limit_yield(values[~failed], limit.lower, limit.upper, conf_level)
            y = dataclasses.replace(y, cpk=capability.cpk, cpk_low=capability.cpk_low, cpk_high=capability.cpk_high)
        rows.append(_yield_row(limit.metric, limit.lower, limit.upper, y, int(failed.sum())))
    failed = np.zeros(len(results), dtype=bool)
    for limit in limits.values():
        failed |= _column_and_failures(results, limit.metric)[1]
    joint = limit_yield(None, conforming=ok.all(axis=1), conf_level=conf_level)
    rows.append(_yield_row(JOINT, None, None, joint, int(failed.sum())))
    return pd.DataFrame(rows, columns=LIMIT_YIELD_COLUMNS).astype({"n_samples": "int64", "n_failed_runs": "int64",
                                                                   "n_out_of_spec": "int64"})


def _yield_row(metric, lower, upper, y, n_failed: int) -> dict:
    nan = math.nan
    return {"metric": metric, "lower_limit": nan if lower is None else lower,
            "upper_limit": nan if upper is None else upper, "n_samples": y.n, "n_failed_runs": n_failed,
            "n_out_of_spec": y.n_out,
            "yield_pct": 100 * y.yield_fraction, "yield_low_pct": 100 * y.yield_low,
            "yield_high_pct": 100 * y.yield_high, "out_of_spec_ppm": y.ppm, "out_of_spec_low_ppm": y.ppm_low,
            "out_of_spec_high_ppm": y.ppm_high, "cpk": y.cpk, "cpk_low": y.cpk_low, "cpk_high": y.cpk_high}
