"""Ranked plots of the analyses (matplotlib, Agg backend: files only, no display).

* :func:`plot_local_ranking`: tornado / Pareto chart of the local
  sensitivities at a reference magnitude, ``max |TE|`` and peak-to-peak side
  by side, each ranked on its own; bars from unreliable stencils (kinks)
  are hatched.
* :func:`plot_sensitivity_curves`: S(e) per error type, both metrics,
  unreliable points as open markers.
* :func:`plot_sobol_ranking`: total indices with confidence bars, and S1,
  both metrics, ranked.
* :func:`plot_surrogate_sobol`: total indices of the polynomial-chaos
  surrogate (bootstrap interval) beside SALib's, both metrics.
* :func:`plot_allocation_path`: relative cost against the predicted yield
  along the allocation optimiser's iterates, with the target.
* :func:`plot_te_distribution`: histogram of the Monte Carlo ``max |TE|``
  (the scenario's spec metric) with the spec limit.
* :func:`plot_acceptance_distribution`: histograms of the Monte Carlo lost
  motion and torsional rigidity with their limits (an ``acceptance`` scenario).

The local and Sobol' figures draw a panel per metric of their table: the TE
metrics, and lost motion and torsional rigidity where the table has them.

Every function writes ``path`` (format from its suffix) and returns it.

Example
-------
>>> import pandas as pd, tempfile, pathlib
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> results = pd.DataFrame({"te_max_abs_arcsec": [140.0, 145.0, 155.0], "te_p2p_arcsec": [20.0, 25.0, 30.0]})
>>> with tempfile.TemporaryDirectory() as tmp:
...     path = plot_te_distribution(results, Scenario.from_dict(EXAMPLE_SCENARIO), pathlib.Path(tmp) / "te.png")
...     path.stat().st_size > 0
True
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before pyplot: no display in workers or CI
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from rvmodel.study.local import NOMINAL_PREFIX  # noqa: E402
from rvmodel.io.tables import atomic_write  # noqa: E402

__all__ = ["plot_acceptance_distribution", "plot_allocation_path", "plot_local_ranking", "plot_sensitivity_curves",
           "plot_sobol_ranking", "plot_surrogate_sobol", "plot_te_distribution", "plot_assembly_comparison"]

_METRIC_TITLES = {"te_max_abs": "max |TE|", "te_p2p": "peak-to-peak TE"}
#: The acceptance metrics' panels, drawn where a table has them (an ``acceptance`` scenario):
#: title, the results column, and the unit of the metric.
_ACCEPTANCE_PANELS = {"lost_motion": ("lost motion", "lost_motion_arcmin", "arcmin"),
                      "torsional_rigidity": ("torsional rigidity", "torsional_rigidity_n_m_per_arcmin", "N m/arcmin")}


def _local_metrics(table: pd.DataFrame) -> dict[str, tuple[str, str, str]]:
    """The metrics of a local table, name -> (title, slope column, unit of the slope)."""
    metrics = {m: (t, f"s_{m}_arcsec_per_um", "arcsec/um") for m, t in _METRIC_TITLES.items()}
    for name, (title, column, unit) in _ACCEPTANCE_PANELS.items():
        if f"s_{column}_per_um" in table.columns:
            metrics[name] = (title, f"s_{column}_per_um", f"{unit} per um")
    return metrics


def _index_metrics(indices: pd.DataFrame) -> dict[str, str]:
    """The metrics of a Sobol' table, name -> title: the TE metrics and the acceptance ones it has."""
    present = set(indices["metric"])
    return dict(_METRIC_TITLES) | {m: p[0] for m, p in _ACCEPTANCE_PANELS.items() if m in present}


def _save(figure, path) -> Path:
    path = Path(path)
    kind = path.suffix.lstrip(".").lower() or "png"
    # no timestamp in the file, so reruns give identical bytes; written atomically
    try:
        atomic_write(path, lambda sink: figure.savefig(sink, format=kind, dpi=120, bbox_inches="tight",
                                                       metadata={"Software": None} if kind == "png" else None))
    finally:
        plt.close(figure)
    return path


def _panels(count: int, width: float, height: float):
    """A figure of ``count`` panels, two a row; the unused last one hidden."""
    rows = (count + 1) // 2
    figure, axes = plt.subplots(rows, 2, figsize=(2 * width, rows * height), constrained_layout=True, squeeze=False)
    axes = axes.ravel()
    for axis in axes[count:]:
        axis.set_visible(False)
    return figure, axes


def _single(local_table: pd.DataFrame) -> pd.DataFrame:
    single = local_table[~local_table["error_type"].str.startswith(NOMINAL_PREFIX)]
    if single.empty:
        raise ValueError("local_table: no single-type rows to plot")
    return single


def plot_local_ranking(local_table: pd.DataFrame, path, magnitude_um: float | None = None) -> Path:
    """Tornado chart of |S| at ``magnitude_um`` (default: the median of the grid; the
    nearest grid point is used), both metrics side by side, unreliable bars hatched."""
    single = _single(local_table)
    grid = np.sort(single["magnitude_um"].unique())
    target = float(np.median(grid)) if magnitude_um is None else float(magnitude_um)
    reference = grid[np.argmin(np.abs(grid - target))]
    at = single[single["magnitude_um"] == reference]
    metrics = _local_metrics(local_table)
    figure, axes = _panels(len(metrics), 5.5, 0.45 * len(at) + 1.8)
    for axis, (metric, (title, column, unit)) in zip(axes, metrics.items()):
        ranked = at.assign(size=at[column].abs()).sort_values("size")
        reliable = ranked[f"reliable_{metric}"].to_numpy()
        bars = axis.barh(ranked["label"], ranked["size"],
                         color=np.where(ranked[column] >= 0, "tab:blue", "tab:orange"))
        for bar, ok in zip(bars, reliable):
            if not ok:
                bar.set_hatch("//")
                bar.set_edgecolor("black")
        axis.set_xlabel(f"|S| ({unit})")
        axis.set_title(f"{title} at e = {reference:g} um")
        axis.grid(axis="x", alpha=0.3)
    figure.suptitle("Local sensitivity (blue: S > 0, orange: S < 0, hatched: stencil straddles a kink)",
                    fontsize=10)
    return _save(figure, path)


def plot_sensitivity_curves(local_table: pd.DataFrame, path) -> Path:
    """S(e) of every error type, one panel per metric; open markers where unreliable."""
    single = _single(local_table)
    metrics = _local_metrics(local_table)
    figure, axes = _panels(len(metrics), 6, 4.5)
    for axis, (metric, (title, column, unit)) in zip(axes, metrics.items()):
        for type_id, curve in single.groupby("error_type", sort=False):
            curve = curve.sort_values("magnitude_um")
            line, = axis.plot(curve["magnitude_um"], curve[column], "-", label=curve["label"].iloc[0])
            bad = ~curve[f"reliable_{metric}"].to_numpy()
            axis.plot(curve["magnitude_um"][~bad], curve[column][~bad], "o", ms=3, color=line.get_color())
            axis.plot(curve["magnitude_um"][bad], curve[column][bad], "o", ms=5, mfc="none", color=line.get_color())
        axis.axhline(0.0, color="grey", lw=0.8)
        axis.set_xlabel("error magnitude e (um)")
        axis.set_ylabel(f"S of {title} ({unit})")
        axis.set_title(title)
        axis.grid(alpha=0.3)
    axes[len(metrics) - 1].legend(fontsize=7, loc="best")
    figure.suptitle("Five-point sensitivity S(e), open markers: unreliable (kink)", fontsize=10)
    return _save(figure, path)


def _bar_pair(axis, labels, upper, lower, xlabel: str, title: str) -> None:
    """Two horizontal bars per label, each (values, error bars, legend label, colour)."""
    y = np.arange(len(labels))
    for offset, (values, error, label, color) in ((0.2, upper), (-0.2, lower)):
        axis.barh(y + offset, values, height=0.4, xerr=error, capsize=3, label=label, color=color)
    axis.set_yticks(y, labels)
    axis.set_xlabel(xlabel)
    axis.set_title(title)
    axis.grid(axis="x", alpha=0.3)


def plot_sobol_ranking(indices: pd.DataFrame, path) -> Path:
    """Total indices ST with confidence bars and first-order S1, ranked by ST, both metrics."""
    metrics = _index_metrics(indices)
    figure, axes = _panels(len(metrics), 5.5, 0.45 * indices["error_type"].nunique() + 1.8)
    for axis, (metric, title) in zip(axes, metrics.items()):
        table = indices[indices["metric"] == metric].sort_values("st")
        if table.empty:
            raise ValueError(f"indices: no rows for metric {metric!r}")
        _bar_pair(axis, table["label"], (table["st"], table["st_conf"], "ST (total)", "tab:blue"),
                  (table["s1"], table["s1_conf"], "S1 (first order)", "tab:grey"), "Sobol' index", title)
        if table["st"].isna().all():   # refused: the Saltelli design has failed runs
            axis.text(0.5, 0.5, "not computed:\nfailed runs in the design\n(report: Failed runs)",
                      transform=axis.transAxes, ha="center", va="center")
            continue
        axis.set_xlim(left=min(0.0, float((table[["s1", "st"]].min().min()))))
    axes[0].legend(fontsize=8, loc="lower right")
    figure.suptitle("Global sensitivity (bars: bootstrap confidence intervals)", fontsize=10)
    return _save(figure, path)


def plot_te_distribution(results: pd.DataFrame, scenario, path) -> Path:
    """Histogram of the Monte Carlo spec metric (``max |TE|`` by default) with the spec limit."""
    column = f"{scenario.spec_metric}_arcsec"
    values = results[column].to_numpy(dtype=float)
    n_failed = int((~np.isfinite(values)).sum())   # failed runs: no value to draw, counted in the title
    values = values[np.isfinite(values)]
    if values.size == 0:
        raise ValueError(f"results.{column}: no finite values to plot")
    limit = scenario.limits[column].upper if column in scenario.limits else None
    figure, axis = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    axis.hist(values, bins=max(10, min(60, int(np.sqrt(values.size)) * 2)), color="tab:blue", alpha=0.8)
    out = 0.0
    if limit is not None:
        axis.axvline(limit, color="tab:red", lw=2, label=f"spec limit {limit:g} arcsec")
        out = float(np.mean(values > limit)) * 100
        axis.legend()
    axis.set_xlabel(f"{_METRIC_TITLES[scenario.spec_metric]} (arcsec)")
    axis.set_ylabel("reducers")
    failed = f" ({n_failed} failed runs, not drawn)" if n_failed else ""
    axis.set_title(f"{scenario.name}: {values.size} Monte Carlo units{failed}, {out:.2f} % above the limit")
    return _save(figure, path)


def plot_acceptance_distribution(results: pd.DataFrame, scenario, path) -> Path:
    """Histograms of the Monte Carlo lost motion and torsional rigidity (an ``acceptance``
    scenario's runs), with the scenario's limits on them."""
    figure, axes = plt.subplots(1, 2, figsize=(12, 4.2), constrained_layout=True)
    for axis, (title, column, unit) in zip(axes, _ACCEPTANCE_PANELS.values()):
        if column not in results.columns:
            raise ValueError(f"results: missing column {column!r} (a scenario without an acceptance section?)")
        values = results[column].to_numpy(dtype=float)
        values = values[np.isfinite(values)]
        if values.size == 0:
            raise ValueError(f"results.{column}: no finite values to plot")
        axis.hist(values, bins=max(10, min(60, int(np.sqrt(values.size)) * 2)), color="tab:blue", alpha=0.8)
        limit = scenario.limits.get(column)
        for side, value in (("min", None if limit is None else limit.lower),
                            ("max", None if limit is None else limit.upper)):
            if value is not None:
                axis.axvline(value, color="tab:red", lw=2, label=f"{side} {value:g} {unit}")
        if limit is not None:
            axis.legend()
        axis.set_xlabel(f"{title} ({unit})")
        axis.set_ylabel("reducers")
        axis.set_title(title)
    figure.suptitle(f"{scenario.name}: {len(results)} Monte Carlo units, the torsion test's figures", fontsize=10)
    return _save(figure, path)


def plot_assembly_comparison(comparison: pd.DataFrame, spec_limit_arcsec: float, path) -> Path:
    """Selective against random assembly of the same lots: histograms of the random
    assemblies' units within spec and worst TE (additive model), with the selective and
    as-built assemblies marked (additive model dashed, full model solid)."""
    metric = _METRIC_TITLES.get(comparison["metric"].iloc[0], comparison["metric"].iloc[0])
    random = comparison[(comparison["assembly"] == "random") & (comparison["evaluated_by"] == "surrogate")]
    n_units = int(comparison["n_units"].iloc[0])
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    left.hist(random["units_in_spec"], bins=np.arange(-0.5, n_units + 1.5), color="0.75",
              label=f"random assembly ({len(random)})")
    right.hist(random["worst_arcsec"], bins=30, color="0.75", label=f"random assembly ({len(random)})")
    right.axvline(spec_limit_arcsec, color="k", lw=1, ls=":", label=f"spec limit {spec_limit_arcsec:g} arcsec")
    for name, color in (("selective", "C3"), ("as_built", "C0")):
        for by, style in (("surrogate", "--"), ("model", "-")):
            rows = comparison[(comparison["assembly"] == name) & (comparison["evaluated_by"] == by)]
            if rows.empty:
                continue
            label = f"{name.replace('_', '-')} ({'additive model' if by == 'surrogate' else 'model'})"
            left.axvline(rows["units_in_spec"].iloc[0], color=color, ls=style, lw=1.5, label=label)
            right.axvline(rows["worst_arcsec"].iloc[0], color=color, ls=style, lw=1.5, label=label)
    left.set_xlabel(f"units within spec (of {n_units})")
    left.set_ylabel("assemblies")
    right.set_xlabel(f"worst unit's {metric} (arcsec)")
    right.set_ylabel("assemblies")
    left.legend(fontsize=7, loc="upper left")
    right.legend(fontsize=7, loc="upper right")
    figure.suptitle(f"Selective against random assembly of the same measured lots ({metric})")
    return _save(figure, path)


def plot_surrogate_sobol(surrogate_sobol: pd.DataFrame, path) -> Path:
    """ST of the surrogate (bootstrap interval) beside SALib's ST (confidence bar), both metrics; the
    chaos' ST corrected by the model's runs (``st_corrected``, its interval) as a marker."""
    figure, axes = plt.subplots(1, 2, figsize=(11, 0.45 * surrogate_sobol["error_type"].nunique() + 1.8),
                                constrained_layout=True)
    for axis, metric in zip(axes, _METRIC_TITLES):
        table = surrogate_sobol[surrogate_sobol["metric"] == metric].sort_values("salib_st")
        chaos_error = np.vstack([table["st"] - table["st_low"], table["st_high"] - table["st"]]).clip(min=0)
        _bar_pair(axis, table["label"], (table["st"], chaos_error, "ST, polynomial chaos", "tab:green"),
                  (table["salib_st"], table["salib_st_conf"], "ST, SALib (Saltelli)", "tab:blue"),
                  "total Sobol' index", _METRIC_TITLES[metric])
        if "st_corrected" in table and table["st_corrected"].notna().any():
            corrected_error = np.vstack([table["st_corrected"] - table["st_corrected_low"],
                                         table["st_corrected_high"] - table["st_corrected"]]).clip(min=0)
            axis.errorbar(table["st_corrected"], np.arange(len(table)) + 0.2, xerr=corrected_error, fmt="D", ms=4,
                          color="tab:red", capsize=2, label="ST, chaos corrected by the runs")
    axes[0].legend(fontsize=8, loc="lower right")
    figure.suptitle("Surrogate against SALib (bars: intervals)", fontsize=10)
    return _save(figure, path)


def plot_allocation_path(path_table: pd.DataFrame, target_yield: float, path) -> Path:
    """Relative cost against predicted yield along the optimiser's iterates; the target as a line."""
    figure, axis = plt.subplots(figsize=(7, 4.2), constrained_layout=True)
    failed = 100.0 - path_table["predicted_yield_pct"].to_numpy()
    axis.plot(np.clip(failed, 1e-4, None), path_table["relative_cost"], "-o", ms=3, color="tab:blue")
    axis.plot(max(failed[0], 1e-4), path_table["relative_cost"].iloc[0], "s", color="black", label="today's widths")
    axis.plot(max(failed[-1], 1e-4), path_table["relative_cost"].iloc[-1], "*", ms=12, color="tab:red",
              label="allocated")
    axis.axvline(100.0 * (1.0 - target_yield), color="tab:red", lw=1, ls="--", label="target")
    axis.set_xscale("log")
    axis.set_xlabel("predicted out of spec (%)")
    axis.set_ylabel("cost relative to today's widths")
    axis.set_title("Tolerance allocation: the optimiser's path")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return _save(figure, path)
