"""Global (variance-based) sensitivity of the TE metrics to the scenario's error types.

Sobol' first-order indices ``S1`` and total indices ``ST``, with bootstrap
confidence intervals, of ``max |TE|`` and of the peak-to-peak TE, from the
Saltelli design of :func:`~rvmodel.study.design.sample_design` (scenario,
'sobol') and its results (:func:`~rvmodel.study.runner.evaluate_design`).
The convergence table repeats the analysis on the nested prefixes
``N = 2**k`` of the same design, so it costs no extra model runs.

How to read the indices
-----------------------

There is one index per error type, whatever its mode.

* ``S1`` of a type is the share of the variance of the metric that the type
  explains alone: how much the variance would drop, on average, if that
  type's value(s) were known exactly.  ``ST`` adds everything the type
  takes part in through interactions with the others: it is the variance
  that remains, on average, when all the *other* types are fixed, as a share
  of the total.  ``ST >= S1``;
  ``ST - S1`` measures interactions, e.g. a clearance that only matters once
  an eccentricity has closed it.  An error type with ``ST`` near zero can be
  given a looser tolerance without changing the spread of the output.
* In ``pattern`` mode the type has one input, the magnitude of the source's
  fixed shape, so its index answers: how much of the TE spread comes from
  how *large* this error is, with its shape and phase fixed.
* In ``unit`` mode the type's inputs are every element's own deviation and
  phase (40 pin deviations, 6 cam magnitudes and 6 phases, ...), sampled
  together as one SALib group.  Its index is the share of the TE variance
  due to the *whole unit-to-unit variation* of that type: sizes, directions
  and how they combine over the elements.  It is not a per-element figure,
  and it is not comparable one-to-one with the pattern-mode index of the
  same type: random phases partly cancel (three carrier holes with random
  directions rarely push the same way), so unit-mode indices are typically
  smaller for phase-sensitive errors and include effects (e.g. a cam error
  partly compensated by the opposite cam) that no fixed pattern has.
* ``*_conf`` are the half-widths of the bootstrap confidence intervals at
  ``conf_level``.  Small negative estimates, and ``S1`` slightly above
  ``ST``, are Monte Carlo noise around zero or around equality; read the
  convergence table before trusting differences smaller than the intervals.
* With the scenario's ``acceptance`` section the indices of the lost motion
  (``lost_motion``) and of the torsional rigidity (``torsional_rigidity``)
  are given beside the TE metrics', from the same runs (each ran the torsion
  test).  :func:`linear_vs_sobol` stays with the TE metrics.
* ``max |TE|`` under load contains the wind-up, which errors shift as a
  whole (a constant offset); ``te_p2p`` does not.  Ranking by both shows
  which errors make the output wander and which only offset it.

Linear versus global.  :func:`linear_vs_sobol` puts beside each total index
the percentage contribution to variance of the linearised model,
``100 (S_i sigma_i)**2 / sum_j (S_j sigma_j)**2`` with ``S_i`` the local
(five-point) sensitivity of the pattern and ``sigma_i`` the standard
deviation of the type's distribution, the RSS designer's view.  Types where
the two shares differ by more than 10 percentage points, or where one share
is at least twice the other and they are at least 3 points apart, are
flagged (:func:`rvmodel.methods.sobol.flag_disagreement`): the
linearisation misses curvature, kinks (max over peaks) or interactions
there.  For unit-mode types the pattern sensitivity is only a proxy of the
type's per-element sensitivities, so a flag there is expected and says that
the unit-to-unit variation is not the source's pattern.

Failed runs.  Saltelli's estimators combine the rows of the design by
position (each base row with its cross rows), so they need every row: a
design with a failed run (:mod:`~rvmodel.study.runner`) cannot be analysed,
and dropping or imputing rows would bias every index silently.
:func:`sobol_indices` then refuses the scenario's Sobol' analysis: its
indices are NaN, its convergence table empty, and :func:`saltelli_refusal`
gives the message (which runs failed) that the report prints; the linear
shares beside NaN indices have nothing to compare with (``disagree`` false).

Reference: Saltelli et al. (2010), Comput. Phys. Commun. 181, 259-270;
Saltelli et al. (2008), Global Sensitivity Analysis: The Primer, Wiley,
chapter 4; Herman & Usher (2017), J. Open Source Softw. 2(9), 97.

Example
-------
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> from rvmodel.study.design import sample_design
>>> from rvmodel.study.runner import evaluate_design
>>> scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "solver": {"steps_per_crank_rev": 8},
...                                "sobol": {"n_base": 4, "n_resamples": 10}})
>>> design = sample_design(scenario, "sobol")
>>> indices, convergence = sobol_indices(scenario, design, evaluate_design(scenario, design))
>>> sorted(set(indices["metric"])), len(indices)
(['te_max_abs', 'te_p2p'], 8)
"""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from rvmodel.study.catalogue import ERROR_TYPES
from rvmodel.study.design import design_problem
from rvmodel.study.local import NOMINAL_PREFIX
from rvmodel.study.runner import analysed_metrics, failed_runs
from rvmodel.methods import sobol

__all__ = ["INDEX_COLUMNS", "CONVERGENCE_COLUMNS", "LINEAR_VS_SOBOL_COLUMNS", "SECOND_ORDER_COLUMNS",
           "saltelli_refusal", "sobol_indices", "sobol_second_order", "linear_vs_sobol"]

METRICS = ("te_max_abs", "te_p2p")  # the TE metrics, always analysed (linear_vs_sobol: these only)
INDEX_COLUMNS = ["error_type", "label", "metric", "s1", "s1_conf", "st", "st_conf"]
CONVERGENCE_COLUMNS = ["n_base"] + INDEX_COLUMNS
SECOND_ORDER_COLUMNS = ["error_type_1", "error_type_2", "metric", "s2", "s2_conf"]
LINEAR_VS_SOBOL_COLUMNS = ["error_type", "label", "metric", "mode", "s_arcsec_per_um", "std_um", "linear_pct",
                           "st", "sobol_share_pct", "disagree"]
_RENAME = {"input": "error_type", "S1": "s1", "S1_conf": "s1_conf", "ST": "st", "ST_conf": "st_conf"}


def _outputs(scenario, design: pd.DataFrame, results: pd.DataFrame) -> dict[str, np.ndarray]:
    """The metric vectors in the design's row order, after checking the design is the Saltelli one."""
    problem = design_problem(scenario)
    if list(design.columns) != ["sample_id"] + problem["names"]:
        raise ValueError("design: its columns are not those of sample_design(scenario, 'sobol')")
    groups = len(scenario.error_types)
    step = 2 * groups + 2 if scenario.sobol.second_order else groups + 2
    if len(design) != scenario.sobol.n_base * step:
        raise ValueError(f"design: expected n_base * {step} = {scenario.sobol.n_base * step} rows of the "
                         f"Saltelli design, got {len(design)} (a Monte Carlo design cannot be analysed here)")
    merged = _merged(design, results)
    outputs = {}
    for metric, column in analysed_metrics(scenario).items():
        if column not in merged.columns:
            raise ValueError(f"results: missing column {column!r} (the scenario's acceptance section asks for it)")
        y = merged[column].to_numpy(dtype=float)
        if not np.all(np.isfinite(y)):
            raise ValueError(f"results.{column}: {int((~np.isfinite(y)).sum())} missing or failed runs; "
                             "the Saltelli estimators need every row")
        outputs[metric] = y
    return outputs


def _merged(design: pd.DataFrame, results: pd.DataFrame) -> pd.DataFrame:
    return design[["sample_id"]].merge(results, on="sample_id", how="left", validate="one_to_one")


def saltelli_refusal(design: pd.DataFrame, results: pd.DataFrame) -> str | None:
    """Why the Sobol' analysis of these runs is refused (None: every row of the design
    has a run that converged).

    >>> design = pd.DataFrame({"sample_id": [0, 1, 2]})
    >>> results = pd.DataFrame({"sample_id": [0, 1, 2], "newton_iterations_max": [5, -1, 4],
    ...                         "time_steps_per_crank_rev": [8, -1, 8], "te_max_abs_arcsec": [1.0, np.nan, 2.0],
    ...                         "te_p2p_arcsec": [0.5, np.nan, 0.7]})
    >>> saltelli_refusal(design, results)
    "Sobol' indices not computed: 1 of the 3 runs of the Saltelli design failed (sample_id 1); its estimators combine the rows by position and need every one"
    """
    merged = _merged(design, results)
    metrics = merged[[f"{m}_arcsec" for m in METRICS]].to_numpy(dtype=float)
    failed = ~np.isfinite(metrics).all(axis=1)
    if "newton_iterations_max" in merged.columns:
        failed |= failed_runs(merged.fillna({"newton_iterations_max": -1, "time_steps_per_crank_rev": -1}))
    if not failed.any():
        return None
    ids = merged.loc[failed, "sample_id"].tolist()
    shown = ", ".join(map(str, ids[:10])) + (", ..." if len(ids) > 10 else "")
    return (f"Sobol' indices not computed: {len(ids)} of the {len(merged)} runs of the Saltelli design failed "
            f"(sample_id {shown}); its estimators combine the rows by position and need every one")


def _tidy(frame: pd.DataFrame, metric: str) -> pd.DataFrame:
    frame = frame.rename(columns=_RENAME)
    frame.insert(frame.columns.get_loc("error_type") + 1, "label", [ERROR_TYPES[t].label for t in frame["error_type"]])
    frame.insert(frame.columns.get_loc("label") + 1, "metric", metric)
    return frame


def sobol_indices(scenario, design: pd.DataFrame, results: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """First-order and total Sobol' indices per error type and metric, and their convergence table.

    Returns ``(indices, convergence)``: ``indices`` has :data:`INDEX_COLUMNS`,
    ``convergence`` adds ``n_base`` (N = 2**k prefixes from
    ``scenario.sobol.min_k`` up to the full design, whose rows equal ``indices``).
    Bootstrap seeded by ``scenario.seed_sobol``.  With a failed run in the design the
    analysis is refused, with a RuntimeWarning: NaN indices, an empty convergence
    table (:func:`saltelli_refusal` says why).
    """
    refusal = saltelli_refusal(design, results)
    if refusal is not None:
        _outputs(scenario, design, results.fillna(0.0))   # the design is checked all the same
        warnings.warn(refusal, RuntimeWarning, stacklevel=2)
        types = list(scenario.error_types) * len(METRICS)
        indices = pd.DataFrame({"error_type": types, "label": [ERROR_TYPES[t].label for t in types],
                                "metric": np.repeat(METRICS, len(scenario.error_types))}
                               | dict.fromkeys(["s1", "s1_conf", "st", "st_conf"], np.nan))
        convergence = pd.DataFrame({c: pd.Series(dtype="int64" if c == "n_base" else
                                                 ("str" if c in ("error_type", "label", "metric") else "float64"))
                                    for c in CONVERGENCE_COLUMNS})
        return indices[INDEX_COLUMNS], convergence
    problem = design_problem(scenario)
    settings = scenario.sobol
    indices, convergence = [], []
    for metric, y in _outputs(scenario, design, results).items():
        table = sobol.analyze(problem, y, second_order=settings.second_order, n_resamples=settings.n_resamples,
                              conf_level=settings.conf_level, seed=scenario.seed_sobol)
        if settings.second_order:
            table = table[0]
        indices.append(_tidy(table, metric))
        steps = sobol.convergence_table(problem, y, settings.n_base, second_order=settings.second_order,
                                        min_k=settings.min_k, n_resamples=settings.n_resamples,
                                        conf_level=settings.conf_level, seed=scenario.seed_sobol)
        convergence.append(_tidy(steps, metric))
    return (pd.concat(indices, ignore_index=True)[INDEX_COLUMNS],
            pd.concat(convergence, ignore_index=True)[CONVERGENCE_COLUMNS])


def sobol_second_order(scenario, design: pd.DataFrame, results: pd.DataFrame) -> pd.DataFrame:
    """Second-order indices S2 per pair of error types and metric (needs ``sobol.second_order: true``)."""
    if not scenario.sobol.second_order:
        raise ValueError("scenario.sobol.second_order: must be true for second-order indices")
    problem = design_problem(scenario)
    settings = scenario.sobol
    frames = []
    for metric, y in _outputs(scenario, design, results).items():
        _, second = sobol.analyze(problem, y, second_order=True, n_resamples=settings.n_resamples,
                                  conf_level=settings.conf_level, seed=scenario.seed_sobol)
        second = second.rename(columns={"input_1": "error_type_1", "input_2": "error_type_2",
                                        "S2": "s2", "S2_conf": "s2_conf"})
        second.insert(2, "metric", metric)
        frames.append(second)
    return pd.concat(frames, ignore_index=True)[SECOND_ORDER_COLUMNS]


def _local_slope(scenario, local_table: pd.DataFrame, type_id: str, metric: str) -> float:
    """S (arcsec/um) of the type's pattern at its nominal magnitude.

    From the nominal-set row when the local table has one (all errors present,
    the linearisation point of the RSS view); otherwise interpolated on the
    single-type curve S(e) at the nominal magnitude |x0|, clamped to the grid.
    """
    column = f"s_{metric}_arcsec_per_um"
    nominal = local_table[local_table["error_type"] == NOMINAL_PREFIX + type_id]
    if len(nominal):
        return float(nominal[column].iloc[0])
    curve = local_table[local_table["error_type"] == type_id].sort_values("magnitude_um")
    if curve.empty:
        raise ValueError(f"local_table: no rows for error type {type_id!r}")
    x0 = abs(scenario.error_types[type_id].distribution.nominal_um)
    return float(np.interp(x0, curve["magnitude_um"], curve[column]))


def linear_vs_sobol(scenario, local_table: pd.DataFrame, indices: pd.DataFrame,
                    threshold_pct: float = 10.0) -> pd.DataFrame:
    """Linearised (RSS) variance shares beside the Sobol' total-index shares, per type and metric.

    ``disagree`` is true where the two shares differ by more than
    ``threshold_pct`` percentage points, or where one is at least twice the other
    and they differ by 3 points or more (:func:`rvmodel.methods.sobol.flag_disagreement`).
    A metric whose slopes or indices are NaN (failed runs) has NaN shares on that side
    and ``disagree`` false.
    """
    rows = []
    types = list(scenario.error_types)
    for metric in METRICS:
        st_table = indices[indices["metric"] == metric].set_index("error_type")
        missing = [t for t in types if t not in st_table.index]
        if missing:
            raise ValueError(f"indices: no {metric} rows for {missing}")
        slopes = np.array([_local_slope(scenario, local_table, t, metric) for t in types])
        stds = np.array([scenario.error_types[t].distribution.std_um for t in types])
        st = st_table.loc[types, "st"].to_numpy(dtype=float)
        # a failed local stencil (NaN slope) or a refused Sobol' analysis (NaN ST): the
        # shares of that side are NaN, and nothing is compared
        nan = np.full(len(types), np.nan)
        linear_pct = sobol.linear_variance_contribution(slopes, stds) if np.isfinite(slopes).all() else nan
        clipped = np.clip(st, 0.0, None)
        share = 100.0 * clipped / clipped.sum() if np.isfinite(st).all() else nan
        disagree = (sobol.flag_disagreement(linear_pct, st, threshold=threshold_pct)
                    if np.isfinite(linear_pct).all() and np.isfinite(share).all() else np.zeros(len(types), bool))
        for i, t in enumerate(types):
            rows.append({"error_type": t, "label": ERROR_TYPES[t].label, "metric": metric,
                         "mode": scenario.error_types[t].mode, "s_arcsec_per_um": slopes[i], "std_um": stds[i],
                         "linear_pct": linear_pct[i], "st": st[i], "sobol_share_pct": share[i],
                         "disagree": bool(disagree[i])})
    return pd.DataFrame(rows, columns=LINEAR_VS_SOBOL_COLUMNS)
