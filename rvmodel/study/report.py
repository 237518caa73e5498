"""The Markdown report of one scenario: the rankings of the analyses side by side.

:func:`scenario_report` assembles, from the tables the analyses write, a
short Markdown text with these sections:

* a header line: scenario name and hash, number of error types, operating
  point, solver and resolution, Sobol' base sample N, number of Monte Carlo
  units and the limits (:attr:`~rvmodel.study.scenario.Scenario.limits`);
* **Local sensitivity ranking** (:func:`local_ranking`, from
  :func:`~rvmodel.study.local.local_sensitivity`): per error type, the
  mean ``|S|`` of ``max |TE|`` and of the peak-to-peak TE over the
  magnitude sweep (the source's pattern of one type at a time, the
  ``nominal:<type>`` rows left out), in arcsec/um, and the p2p one in
  urad/um too, each metric ranked on its own, and how many stencils of the
  sweep straddle a kink (``reliable_*`` false: the ``h`` and ``h/2``
  estimates disagree);
* **Global (Sobol') ranking** (:func:`sobol_ranking`, from
  :func:`~rvmodel.study.globalsa.sobol_indices`): total (``st``) and
  first-order (``s1``) indices per error type and metric, dimensionless,
  ranked by ``st``;
* **Acceptance ranking** (:func:`acceptance_ranking`), where the scenario has an
  ``acceptance`` section: per error type, the Sobol' total index of each of the
  catalogue's three figures (peak-to-peak TE, lost motion, torsional rigidity),
  ranked each on its own, and the mean ``|S|`` of lost motion (arcmin/um) and
  rigidity (N m/arcmin per um) over the local sweep with their kink counts;
  sorted by the lost-motion rank; and the Monte Carlo spread of the two
  acceptance figures (:func:`~rvmodel.study.montecarlo.acceptance_summary`);
* **Linearised variance shares vs Sobol'** (from
  :func:`~rvmodel.study.globalsa.linear_vs_sobol`): the RSS designer's
  percentage of variance beside the Sobol' total-index share, in percent,
  ``disagree`` where they differ by more than 10 points, or where one is at
  least twice the other and they are 3 points or more apart (the report
  says so under the table);
* **Monte Carlo against the specification** (from
  :func:`~rvmodel.study.montecarlo.monte_carlo_summary`): mean, 99.865 %
  percentile, yield (percent), Cpk and the worst-case and RSS linear stacks,
  in arcsec, per metric; and, when given, the yield of each limit and of all
  jointly with their intervals (:func:`~rvmodel.study.montecarlo.limit_yields`);
* **Failed runs** (:func:`failed_runs_table`): every model run that failed, with
  its design, ``sample_id``, the error set's magnitudes and the failure
  message (or the count of runs that all converged), and what each analysis
  did with them: Monte Carlo counted them out of spec, a local stencil with
  one has NaN sensitivities, a Saltelli design with one has no Sobol' indices;
* the sections of the decision analyses, when given (surrogate, rare-event
  yield, tolerance allocation: :mod:`rvmodel.study.decide`);
* **Plots**: links to the figures, when given.

Every table is sorted by its peak-to-peak rank (ties by error type) and
carries the ``max |TE|`` rank beside it.

How to read the two rankings.  ``max |TE|`` under load includes the
wind-up of the reducer, which an error shifts as a whole: an offset-like
error (a bore clearance, say) moves ``max |TE|`` a lot and the
peak-to-peak hardly at all.  The peak-to-peak TE excludes the wind-up, so
it ranks the errors that make the output *wander* within a revolution.  A
type ranked high on ``max_abs`` but low on ``p2p`` mostly offsets the
output; high on both, it also shapes the error curve.  The local ranking is
the slope of each type's fixed pattern alone; the Sobol' ranking is the
share of the variance over the scenario's distributions, all types varying
together (interactions and unit-to-unit variation included), so the two
need not agree; the linear-vs-Sobol' table says where they do not.

Numbers are printed with three significant digits.

Example
-------
>>> import pandas as pd
>>> local_table = pd.DataFrame({
...     "error_type": ["a", "a", "b", "b"], "magnitude_um": [1.0, 2.0, 1.0, 2.0],
...     "s_te_max_abs_arcsec_per_um": [1.0, 1.0, 3.0, 3.0], "s_te_p2p_arcsec_per_um": [2.0, 2.0, 0.5, 0.5],
...     "s_te_p2p_urad_per_um": [9.7, 9.7, 2.4, 2.4],
...     "reliable_te_max_abs": [True, True, True, False], "reliable_te_p2p": [True] * 4})
>>> ranking = local_ranking(local_table)
>>> ranking["error_type"].tolist(), ranking["rank max_abs"].tolist(), ranking["kinks max_abs/p2p"].tolist()
(['a', 'b'], [2, 1], ['0/0 of 2', '1/0 of 2'])
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from rvmodel.io.tables import atomic_write
from rvmodel.study.design import design_inputs
from rvmodel.study.runner import FAILURE_MESSAGE, failed_runs
from rvmodel.study.globalsa import INDEX_COLUMNS, LINEAR_VS_SOBOL_COLUMNS, METRICS
from rvmodel.study.local import LOCAL_COLUMNS, NOMINAL_PREFIX
from rvmodel.study.montecarlo import ACCEPTANCE_SUMMARY_COLUMNS, LIMIT_YIELD_COLUMNS, MONTE_CARLO_COLUMNS
from rvmodel.study.runner import ACCEPTANCE_ANALYSED

__all__ = ["FAILED_RUNS_COLUMNS", "acceptance_ranking", "failed_runs_table", "limits_text", "local_ranking",
           "markdown_table", "sobol_ranking", "scenario_report", "write_report"]

# Columns read from the local and Sobol' tables, and those of the linear-vs-Sobol' and
# Monte Carlo tables shown as they are.
_LOCAL_USED = ["error_type", "s_te_max_abs_arcsec_per_um", "s_te_p2p_arcsec_per_um", "s_te_p2p_urad_per_um",
               "reliable_te_max_abs", "reliable_te_p2p"]
_INDEX_USED = ["error_type", "metric", "s1", "st"]
_LINEAR_SHOWN = ["error_type", "metric", "mode", "linear_pct", "sobol_share_pct", "disagree"]
_MONTE_CARLO_SHOWN = ["metric", "spec_metric", "n_samples", "n_failed_runs", "mean_arcsec", "p99_865_arcsec", "spec_limit_arcsec",
                      "yield_pct", "cpk", "worst_case_arcsec", "rss_arcsec"]
for _used, _schema_columns in ((_LOCAL_USED, LOCAL_COLUMNS), (_INDEX_USED, INDEX_COLUMNS),
                               (_LINEAR_SHOWN, LINEAR_VS_SOBOL_COLUMNS), (_MONTE_CARLO_SHOWN, MONTE_CARLO_COLUMNS)):
    assert set(_used) <= set(_schema_columns), sorted(set(_used) - set(_schema_columns))
del _used, _schema_columns


def _require(frame: pd.DataFrame, columns: Iterable[str], what: str) -> None:
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"{what}: missing columns {missing}")


def _rank(values: pd.Series) -> pd.Series:
    """1 = largest; ties share the better rank."""
    return values.rank(ascending=False, method="min").astype(int)


def markdown_table(frame: pd.DataFrame, digits: int = 3) -> str:
    """``frame`` as a Markdown pipe table, floats to ``digits`` significant digits
    (NaN, a figure that does not apply, as a dash)."""
    def cell(value):
        if isinstance(value, float):
            return "-" if value != value else f"{value:.{digits}g}"
        # a failure message may hold a pipe or a line break: kept in its cell
        return " ".join(str(value).split()).replace("|", "\\|")
    lines = ["| " + " | ".join(map(str, frame.columns)) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def local_ranking(local_table: pd.DataFrame) -> pd.DataFrame:
    """Per error type: mean |S| over the magnitude sweep for both metrics, ranked, with the
    number of stencils flagged as straddling a kink.

    ``local_table`` has the columns of :data:`~rvmodel.study.local.LOCAL_COLUMNS`
    (the ``nominal:<type>`` rows are ignored).  Returns the columns ``error_type``,
    ``rank p2p``, ``rank max_abs``, ``S te_max_abs (arcsec/um)``, ``S te_p2p (arcsec/um)``,
    ``S te_p2p (urad/um)`` and ``kinks max_abs/p2p`` (``"<n>/<m> of <stencils>"``),
    sorted by ``rank p2p`` then ``error_type``.
    """
    _require(local_table, _LOCAL_USED, "local_table")
    sweep = local_table[~local_table["error_type"].str.startswith(NOMINAL_PREFIX)]
    if sweep.empty:
        raise ValueError("local_table: no single-type rows (only nominal-set rows) to rank")
    rows = []
    for type_id, group in sweep.groupby("error_type", sort=False):
        if "n_failed_runs" in group.columns:   # a failed stencil is not a kink (its S is NaN)
            group = group.assign(**{f"reliable_{m}": group[f"reliable_{m}"] | (group["n_failed_runs"] > 0)
                                    for m in ("te_max_abs", "te_p2p")})
        rows.append({
            "error_type": type_id,
            "S te_max_abs (arcsec/um)": group["s_te_max_abs_arcsec_per_um"].abs().mean(),
            "S te_p2p (arcsec/um)": group["s_te_p2p_arcsec_per_um"].abs().mean(),
            "S te_p2p (urad/um)": group["s_te_p2p_urad_per_um"].abs().mean(),
            "kinks max_abs/p2p": f"{int((~group['reliable_te_max_abs']).sum())}/"
                                 f"{int((~group['reliable_te_p2p']).sum())} of {len(group)}",
        })
    table = pd.DataFrame(rows)
    table.insert(1, "rank p2p", _rank(table["S te_p2p (arcsec/um)"]))
    table.insert(2, "rank max_abs", _rank(table["S te_max_abs (arcsec/um)"]))
    return table.sort_values(["rank p2p", "error_type"]).reset_index(drop=True)


def sobol_ranking(indices: pd.DataFrame) -> pd.DataFrame:
    """Total-order and first-order Sobol' indices per error type, one column pair per metric.

    ``indices`` has the columns of :data:`~rvmodel.study.globalsa.INDEX_COLUMNS`
    with rows for both metrics.  Returns ``error_type``, ``rank p2p``, ``rank max_abs``
    (ranks of ``st``), then ``st <metric>``, ``s1 <metric>`` for ``te_max_abs`` and
    ``te_p2p``, sorted by ``rank p2p`` then ``error_type``.
    """
    _require(indices, _INDEX_USED, "indices")
    missing = [m for m in METRICS if m not in set(indices["metric"])]
    if missing:
        raise ValueError(f"indices: no rows for metric(s) {missing}")
    frames = []
    for metric in METRICS:
        part = indices[indices["metric"] == metric].set_index("error_type")[["st", "s1"]]
        if part.index.has_duplicates:
            raise ValueError(f"indices: repeated error types for metric {metric!r}")
        part.columns = [f"{c} {metric}" for c in part.columns]
        frames.append(part)
    table = pd.concat(frames, axis=1)
    if table.isna().any().any():
        raise ValueError("indices: the metrics do not have the same error types")
    table = table.rename_axis("error_type").reset_index()
    table.insert(1, "rank p2p", _rank(table["st te_p2p"]))
    table.insert(2, "rank max_abs", _rank(table["st te_max_abs"]))
    return table.sort_values(["rank p2p", "error_type"]).reset_index(drop=True)


#: Columns of :func:`failed_runs_table`.
FAILED_RUNS_COLUMNS = ["scenario", "design", "sample_id", "magnitudes", "failure_message"]


def failed_runs_table(scenario, designs: dict | None = None, local_table: pd.DataFrame | None = None) -> pd.DataFrame:
    """Every failed model run of a scenario, one row each (columns :data:`FAILED_RUNS_COLUMNS`).

    ``designs`` maps a design's name ('sobol', 'montecarlo') to its ``(design, results)``
    tables; ``magnitudes`` lists the row's inputs in um (``name=value``, phases left
    out).  A local stencil with failed runs (``n_failed_runs`` of ``local_table``) is
    one row of design 'local', ``sample_id`` -1 and its error type and magnitude.

    >>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
    >>> scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "error_types": {
    ...     "cam_eccentricity": {"mode": "pattern", "distribution": {"kind": "uniform", "low": 0, "high": 10}}}})
    >>> design = pd.DataFrame({"sample_id": [0, 1], "cam_eccentricity_um": [1.0, 2.5]})
    >>> results = pd.DataFrame({"sample_id": [0, 1], "newton_iterations_max": [6, -1],
    ...     "time_steps_per_crank_rev": [8, -1], "failure_message": ["", "ConvergenceError: no convergence"]})
    >>> failed = failed_runs_table(scenario, {"montecarlo": (design, results)})
    >>> failed[["design", "magnitudes", "failure_message"]].iloc[0].tolist(), failed["sample_id"].tolist()
    (['montecarlo', 'cam_eccentricity_um=2.5', 'ConvergenceError: no convergence'], [1])
    """
    rows = []
    magnitudes = [name for name, _ in design_inputs(scenario) if name.endswith("_um")]
    for kind, (design, results) in (designs or {}).items():
        failed = results[failed_runs(results)]
        inputs = design.set_index("sample_id")
        for sample_id, message in zip(failed["sample_id"], failed[FAILURE_MESSAGE]):
            row = inputs.loc[sample_id]
            rows.append({"scenario": scenario.name, "design": kind, "sample_id": int(sample_id),
                         "magnitudes": ", ".join(f"{name}={row[name]:.3g}" for name in magnitudes),
                         "failure_message": message})
    if local_table is not None and "n_failed_runs" in local_table.columns:
        for _, row in local_table[local_table["n_failed_runs"] > 0].iterrows():
            rows.append({"scenario": scenario.name, "design": "local", "sample_id": -1,
                         "magnitudes": f"{row['error_type']} at {row['magnitude_um']:.3g} um "
                                       f"({int(row['n_failed_runs'])} of its stencil's runs)",
                         "failure_message": row["failure_message"]})
    return pd.DataFrame(rows, columns=FAILED_RUNS_COLUMNS).astype({"sample_id": "int64"})


def _failed_runs_section(failed: pd.DataFrame) -> list[str]:
    text = ["## Failed runs", ""]
    if failed.empty:
        return text + ["None: every model run converged.", ""]
    return text + [
        f"{len(failed)} model run{'' if len(failed) == 1 else 's'} failed; their metrics are NaN and their run record -1 in the results tables "
        "(`failure_message` says why). Monte Carlo counts each as out of spec in the yields (and leaves it out "
        "of the spread); a local stencil with one has NaN sensitivities (`n_failed_runs`); a Saltelli design "
        "with one has no Sobol' indices.", "",
        markdown_table(failed), ""]


def _local_failures(local_table: pd.DataFrame) -> list[str]:
    if "n_failed_runs" not in local_table.columns or not (local_table["n_failed_runs"] > 0).any():
        return []
    broken = local_table[local_table["n_failed_runs"] > 0]
    return [f"{len(broken)} stencils had a failed run (NaN sensitivity, left out of the means above): "
            + ", ".join(f"{t} at {m:g} um" for t, m in zip(broken["error_type"], broken["magnitude_um"]))
            + "; see Failed runs.", ""]


def _sobol_section(indices: pd.DataFrame, refusal: str | None) -> list[str]:
    if refusal is None and not indices[["s1", "st"]].isna().all().all():
        return [markdown_table(sobol_ranking(indices)), ""]
    return [(refusal or "Sobol' indices not computed: the Saltelli design has failed runs") + ". "
            "The linear-vs-Sobol' shares below have no Sobol' side; see Failed runs.", ""]


def acceptance_ranking(local_table: pd.DataFrame, indices: pd.DataFrame) -> pd.DataFrame:
    """The tolerances ranked by the catalogue's three acceptance figures.

    ``indices`` (:func:`~rvmodel.study.globalsa.sobol_indices` of an ``acceptance``
    scenario) has rows for ``te_p2p``, ``lost_motion`` and ``torsional_rigidity``;
    ``local_table`` the acceptance columns of :func:`~rvmodel.study.local.local_columns`
    (its ``nominal:<type>`` rows are left out).  Returns ``error_type``, the ranks of
    ``st`` for each figure (``rank p2p``, ``rank lost_motion``, ``rank rigidity``), the
    three ``st``, the mean ``|S|`` of lost motion and rigidity over the sweep and their
    kink counts (``"<n>/<m> of <stencils>"``), sorted by ``rank lost_motion`` then
    ``error_type``.

    >>> indices = pd.DataFrame({"error_type": ["a", "b"] * 3, "metric": ["te_p2p"] * 2 + ["lost_motion"] * 2
    ...                         + ["torsional_rigidity"] * 2, "s1": [0.9, 0.1, 0.2, 0.8, 0.5, 0.5],
    ...                         "st": [0.9, 0.1, 0.2, 0.8, 0.6, 0.4]})
    >>> local_table = pd.DataFrame({"error_type": ["a", "b"], "s_lost_motion_arcmin_per_um": [0.01, 0.2],
    ...     "s_torsional_rigidity_n_m_per_arcmin_per_um": [-1.0, -0.5], "reliable_lost_motion": [True, False],
    ...     "reliable_torsional_rigidity": [True, True]})
    >>> acceptance_ranking(local_table, indices)[["error_type", "rank p2p", "rank lost_motion"]].values.tolist()
    [['b', 2, 1], ['a', 1, 2]]
    """
    names = {"te_p2p": "p2p", "lost_motion": "lost_motion", "torsional_rigidity": "rigidity"}
    _require(indices, _INDEX_USED, "indices")
    slopes = {name: f"s_{column}_per_um" for name, column in ACCEPTANCE_ANALYSED.items()}
    _require(local_table, ["error_type", *slopes.values(), *(f"reliable_{n}" for n in ACCEPTANCE_ANALYSED)],
             "local_table")
    frames = []
    for metric, short in names.items():
        part = indices[indices["metric"] == metric].set_index("error_type")["st"]
        if part.empty:
            raise ValueError(f"indices: no rows for metric {metric!r} (a scenario without an acceptance section?)")
        frames.append(part.rename(f"st {metric}"))
    table = pd.concat(frames, axis=1).rename_axis("error_type").reset_index()
    for position, (metric, short) in enumerate(names.items(), start=1):
        table.insert(position, f"rank {short}", _rank(table[f"st {metric}"]))
    sweep = local_table[~local_table["error_type"].str.startswith(NOMINAL_PREFIX)]
    units = {"lost_motion": "arcmin/um", "torsional_rigidity": "N m/arcmin per um"}
    for name, column in slopes.items():
        mean = sweep.groupby("error_type", sort=False)[column].apply(lambda s: s.abs().mean())
        table[f"S {name} ({units[name]})"] = table["error_type"].map(mean)
    flags = sweep.groupby("error_type", sort=False).apply(
        lambda g: f"{int((~g['reliable_lost_motion']).sum())}/{int((~g['reliable_torsional_rigidity']).sum())} "
                  f"of {len(g)}", include_groups=False)
    table["kinks lost_motion/rigidity"] = table["error_type"].map(flags)
    return table.sort_values(["rank lost_motion", "error_type"]).reset_index(drop=True)


def limits_text(scenario) -> str:
    """The scenario's limits in words, e.g. ``te_p2p_arcsec <= 60, torsional_rigidity_n_m_per_arcmin >= 117``."""
    parts = []
    for limit in scenario.limits.values():
        if limit.lower is not None and limit.upper is not None:
            parts.append(f"{limit.lower:g} <= {limit.metric} <= {limit.upper:g}")
        elif limit.upper is not None:
            parts.append(f"{limit.metric} <= {limit.upper:g}")
        else:
            parts.append(f"{limit.metric} >= {limit.lower:g}")
    return ", ".join(parts)


def scenario_report(scenario, local_table: pd.DataFrame, indices: pd.DataFrame, linear_vs_sobol: pd.DataFrame,
                    monte_carlo_summary: pd.DataFrame, plots: Iterable[str] = (),
                    limit_yields: pd.DataFrame | None = None, sections: Iterable[str] = (),
                    failed_runs: pd.DataFrame | None = None, sobol_refusal: str | None = None,
                    acceptance_summary: pd.DataFrame | None = None) -> str:
    """The Markdown report of ``scenario`` (see the module docstring for its sections).

    Parameters
    ----------
    scenario : Scenario
        The scenario the tables were computed for.
    local_table, indices, linear_vs_sobol, monte_carlo_summary : DataFrame
        The tables of :func:`~rvmodel.study.local.local_sensitivity`,
        :func:`~rvmodel.study.globalsa.sobol_indices` (the indices),
        :func:`~rvmodel.study.globalsa.linear_vs_sobol` and
        :func:`~rvmodel.study.montecarlo.monte_carlo_summary`.
    plots : iterable of str, optional
        Figure paths as they are to appear in the Markdown (relative to the
        report's directory); each becomes an image link named after its file
        stem, under a "Plots" heading.  Without plots there is no such section.
    limit_yields : DataFrame, optional
        :func:`~rvmodel.study.montecarlo.limit_yields` (columns
        :data:`~rvmodel.study.montecarlo.LIMIT_YIELD_COLUMNS`).
    sections : iterable of str, optional
        Further Markdown sections (each starting with its ``##`` heading), put
        before the plots: those of :mod:`rvmodel.study.decide`.
    failed_runs : DataFrame, optional
        :func:`failed_runs_table`; without it there is no "Failed runs" section.
    sobol_refusal : str, optional
        :func:`~rvmodel.study.globalsa.saltelli_refusal` of the Saltelli runs, printed
        in place of the Sobol' ranking (whose indices are then NaN).
    acceptance_summary : DataFrame, optional
        :func:`~rvmodel.study.montecarlo.acceptance_summary`, shown under the acceptance
        ranking (a scenario with an ``acceptance`` section has both).

    Returns
    -------
    str
        The Markdown text, ending with a newline.
    """
    _require(linear_vs_sobol, _LINEAR_SHOWN, "linear_vs_sobol")
    _require(monte_carlo_summary, _MONTE_CARLO_SHOWN, "monte_carlo_summary")
    magnitudes = scenario.local.magnitudes_um
    text = [
        f"# Tolerance study `{scenario.name}`",
        "",
        f"Scenario hash `{scenario.hash()}`; {len(scenario.error_types)} error types; load "
        f"{scenario.load_torque_n_m:g} N m at {scenario.output_speed_rpm:g} rpm; {scenario.solver} solver, "
        f"{scenario.steps_per_crank_rev} steps per crank revolution; Sobol' N = {scenario.sobol.n_base}; "
        f"{scenario.n_montecarlo} Monte Carlo units; limits {limits_text(scenario)}.",
        "",
        "## Local sensitivity ranking (one error type at a time, source's patterns)",
        "",
        f"Mean |dMetric/de| over the sweep {min(magnitudes):g}..{max(magnitudes):g} um "
        f"({len(magnitudes)} magnitudes, five-point stencil h = {scenario.local.rel_step:g} e). "
        "max |TE| includes the load's wind-up, so an offset moves it but not the peak-to-peak; "
        "'kinks' counts stencils whose h and h/2 estimates disagree.",
        "",
        markdown_table(local_ranking(local_table)),
        "",
        *_local_failures(local_table),
        "## Global (Sobol') ranking",
        "",
        *_sobol_section(indices, sobol_refusal),
    ]
    if scenario.acceptance is not None:
        settings = scenario.acceptance
        angles = ", ".join(f"{a:g}" for a in settings.angles_deg())
        text += [
            "## Acceptance ranking (TE peak to peak, lost motion, torsional rigidity)",
            "",
            f"Each run also took the catalogue's torsion test (input locked at {angles} deg, output torque "
            f"0 -> +T_r -> -T_r -> +T_r, T_r = {settings.rated_torque(scenario.simulation_kwargs()['operating']):g} N m, "
            f"{settings.points_per_quarter} steps per quarter; compliance set `{scenario.compliance}`). "
            "Ranks of the Sobol' total index of each figure (all types varying together); mean |S| over the "
            "local sweep (each type's pattern alone). Without friction the hysteresis loss is zero and is not "
            "ranked.",
            "",
            *([markdown_table(acceptance_ranking(local_table, indices)), ""]
              if sobol_refusal is None and not indices["st"].isna().all()
              else ["Not ranked: the Sobol' indices were not computed; see Failed runs.", ""]),
        ]
        if acceptance_summary is not None:
            _require(acceptance_summary, ACCEPTANCE_SUMMARY_COLUMNS, "acceptance_summary")
            text += ["Monte Carlo spread of the acceptance figures (each in the unit its name ends in):", "",
                     markdown_table(acceptance_summary), ""]
    text += [
        "## Linearised variance shares vs Sobol'",
        "",
        markdown_table(linear_vs_sobol[_LINEAR_SHOWN]),
        "",
        "`disagree`: the linear share and the Sobol' share differ by more than 10 percentage points, or one "
        "is at least twice the other and they are 3 points or more apart. The linearisation (one slope per "
        "type, at the nominal set) then misses curvature, a kink of a max over peaks, or interactions, so the "
        "RSS budget should not be trusted for that type; for unit-mode types the pattern's slope is only a "
        "proxy and a flag is expected.",
        "",
        "## Monte Carlo against the specification",
        "",
        markdown_table(monte_carlo_summary[_MONTE_CARLO_SHOWN]),
        "",
    ]
    if limit_yields is not None:
        _require(limit_yields, LIMIT_YIELD_COLUMNS, "limit_yields")
        text += ["Yield of each limit and of all jointly (`all`), exact binomial interval "
                 f"({scenario.sobol.conf_level:g}); Cpk with its normal-theory interval:", "",
                 markdown_table(limit_yields[["metric", "lower_limit", "upper_limit", "n_out_of_spec", "yield_pct",
                                               "yield_low_pct", "yield_high_pct", "cpk", "cpk_low", "cpk_high"]]),
                 ""]
    if failed_runs is not None:
        text += _failed_runs_section(failed_runs)
    for section in sections:
        text += [section.rstrip("\n"), ""]
    plots = [str(p) for p in plots]
    if plots:
        text += ["## Plots", "", *[f"![{os.path.splitext(os.path.basename(p))[0]}]({p})" for p in plots], ""]
    return "\n".join(text)


def write_report(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path.

    The text goes to a temporary file in the same directory (created if
    needed), flushed to disk, then renamed over ``path`` with
    :func:`os.replace`, so an interrupted write never leaves a partial
    report; the temporary file is removed on failure.
    """
    if not isinstance(text, str):
        raise ValueError(f"text must be a str, got {type(text).__name__}")
    return atomic_write(path, lambda sink: sink.write(text), mode="w")
