"""Rule report: a short Markdown summary of one scenario, the rankings side by side."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

import os  # noqa: E402

import pandas as pd  # noqa: E402

from rvmodel.tables import read_table  # noqa: E402

NOMINAL = "nominal:"


def markdown(frame: pd.DataFrame, digits: int = 3) -> str:
    """A pipe table (no tabulate dependency)."""
    def cell(value):
        if isinstance(value, float):
            return f"{value:.{digits}g}"
        return str(value)
    lines = ["| " + " | ".join(map(str, frame.columns)) + " |", "|" + "---|" * len(frame.columns)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join(lines)


def first(frame, *names):
    """The first of ``names`` that is a column of ``frame`` (or None)."""
    return next((name for name in names if name in frame.columns), None)


def local_ranking(local: pd.DataFrame) -> pd.DataFrame:
    """Per error type: mean |S| over the magnitude sweep for both metrics, ranked, with the
    number of stencils flagged as straddling a kink."""
    sweep = local[~local["error_type"].str.startswith(NOMINAL)]
    rows = []
    for type_id, group in sweep.groupby("error_type", sort=False):
        rows.append({
            "error_type": type_id,
            "S te_max_abs (arcsec/um)": group["s_te_max_abs_arcsec_per_um"].abs().mean(),
            "S te_p2p (arcsec/um)": group["s_te_p2p_arcsec_per_um"].abs().mean(),
            "S te_p2p (urad/um)": group["s_te_p2p_urad_per_um"].abs().mean(),
            "kinks max_abs/p2p": f"{int((~group['reliable_te_max_abs']).sum())}/"
                                 f"{int((~group['reliable_te_p2p']).sum())} of {len(group)}",
        })
    table = pd.DataFrame(rows)
    table.insert(1, "rank p2p", table["S te_p2p (arcsec/um)"].rank(ascending=False, method="min").astype(int))
    table.insert(2, "rank max_abs", table["S te_max_abs (arcsec/um)"].rank(ascending=False, method="min").astype(int))
    return table.sort_values(["rank p2p", "error_type"]).reset_index(drop=True)


def sobol_ranking(indices: pd.DataFrame) -> pd.DataFrame:
    """Total-order (and first-order) indices per error type, one column pair per metric."""
    who = first(indices, "error_type", "group", "input", "name")
    metric = first(indices, "metric", "output")
    total, first_order = first(indices, "ST", "st"), first(indices, "S1", "s1")
    frames = []
    for name, group in (indices.groupby(metric, sort=False) if metric else [("metric", indices)]):
        part = group.set_index(who)[[c for c in (total, first_order) if c]]
        part.columns = [f"{c} {name}" for c in part.columns]
        frames.append(part)
    table = pd.concat(frames, axis=1).reset_index()
    ranks = {}
    for label, tag in (("rank p2p", "p2p"), ("rank max_abs", "max_abs")):
        key = next((c for c in table.columns if c.startswith(f"{total} ") and tag in c), None)
        if key is not None:
            ranks[label] = table[key].rank(ascending=False, method="min").astype(int)
    for position, (label, rank) in enumerate(ranks.items(), start=1):
        table.insert(position, label, rank)
    order = list(ranks)[:1] or [who]
    return table.sort_values([*order, who]).reset_index(drop=True)


scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
local, _ = read_table(snakemake.input.local)  # noqa: F821
indices, _ = read_table(snakemake.input.indices)  # noqa: F821
linear, _ = read_table(snakemake.input.linear_vs_sobol)  # noqa: F821
summary, _ = read_table(snakemake.input.montecarlo)  # noqa: F821

out_dir = os.path.dirname(snakemake.output[0])  # noqa: F821
plots = [os.path.relpath(p, out_dir) for p in snakemake.input.plots]  # noqa: F821
text = [
    f"# Tolerance study `{scenario.name}`",
    "",
    f"Scenario hash `{scenario.hash()}`; {len(scenario.error_types)} error types; load "
    f"{scenario.load_torque_n_m:g} N m at {scenario.output_speed_rpm:g} rpm; {scenario.solver} solver, "
    f"{scenario.steps_per_crank_rev} steps per crank revolution; Sobol' N = {scenario.sobol.n_base}; "
    f"{scenario.n_montecarlo} Monte Carlo units; specification {scenario.spec_metric} <= "
    f"{scenario.spec_limit_arcsec:g} arcsec.",
    "",
    "## Local sensitivity ranking (one error type at a time, source's patterns)",
    "",
    f"Mean |dMetric/de| over the sweep {min(scenario.local.magnitudes_um):g}..{max(scenario.local.magnitudes_um):g} um "
    f"({len(scenario.local.magnitudes_um)} magnitudes, five-point stencil h = {scenario.local.rel_step:g} e). "
    "max |TE| includes the load's wind-up, so an offset moves it but not the peak-to-peak; "
    "'kinks' counts stencils whose h and h/2 estimates disagree.",
    "",
    markdown(local_ranking(local)),
    "",
    "## Global (Sobol') ranking",
    "",
    markdown(sobol_ranking(indices)),
    "",
    "## Linearised variance shares vs Sobol'",
    "",
    markdown(linear[[c for c in ("error_type", "metric", "mode", "linear_pct", "sobol_share_pct", "disagree")
                     if c in linear.columns]] if "metric" in linear.columns else linear),
    "",
    "## Monte Carlo against the specification",
    "",
    markdown(summary[[c for c in ("metric", "spec_metric", "n_samples", "mean_arcsec", "p99_865_arcsec",
                                  "spec_limit_arcsec", "yield_pct", "cpk", "worst_case_arcsec", "rss_arcsec")
                      if c in summary.columns]]),
    "",
    "## Plots",
    "",
    *[f"![{os.path.splitext(os.path.basename(p))[0]}]({p})" for p in plots],
    "",
]
with open(snakemake.output[0], "w") as handle:  # noqa: F821
    handle.write("\n".join(text))
log.info("report written")
