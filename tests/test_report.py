"""The Markdown report of a scenario, from tables built by the real analyses on a tiny coarse scenario."""

import doctest
import os

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel.study import report
from rvmodel.study.design import sample_design
from rvmodel.study.globalsa import linear_vs_sobol, sobol_indices
from rvmodel.study.local import NOMINAL_PREFIX, local_sensitivity
from rvmodel.study.montecarlo import monte_carlo_summary
from rvmodel.study.report import local_ranking, scenario_report, sobol_ranking, write_report
from rvmodel.study.runner import evaluate_design


@pytest.fixture(scope="module")
def scenario():
    return small_scenario(error_types=PATTERN_TYPES, sobol={"n_base": 8, "n_resamples": 20},
                          montecarlo={"n_samples": 16})


@pytest.fixture(scope="module")
def tables(scenario):
    local = local_sensitivity(scenario)
    design = sample_design(scenario, "sobol")
    indices, _ = sobol_indices(scenario, design, evaluate_design(scenario, design))
    linear = linear_vs_sobol(scenario, local, indices)
    mc_design = sample_design(scenario, "montecarlo")
    summary = monte_carlo_summary(scenario, evaluate_design(scenario, mc_design), local_table=local)
    return local, indices, linear, summary


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(report)
    assert attempted > 0 and failures == 0


def test_local_ranking_follows_the_mean_sensitivities(scenario, tables):
    local = tables[0]
    ranking = local_ranking(local)
    assert list(ranking.columns) == ["error_type", "rank p2p", "rank max_abs", "S te_max_abs (arcsec/um)",
                                     "S te_p2p (arcsec/um)", "S te_p2p (urad/um)", "kinks max_abs/p2p"]
    assert sorted(ranking["error_type"]) == sorted(PATTERN_TYPES)  # the nominal-set rows are left out
    sweep = local[~local["error_type"].str.startswith(NOMINAL_PREFIX)]
    mean_abs = sweep.groupby("error_type")[["s_te_p2p_arcsec_per_um", "s_te_max_abs_arcsec_per_um"]].agg(
        lambda s: s.abs().mean())
    assert ranking.loc[0, "error_type"] == mean_abs["s_te_p2p_arcsec_per_um"].idxmax()
    assert ranking.loc[0, "rank p2p"] == 1
    np.testing.assert_allclose(ranking["S te_p2p (arcsec/um)"],
                               mean_abs.loc[ranking["error_type"], "s_te_p2p_arcsec_per_um"])
    assert ranking["S te_p2p (arcsec/um)"].is_monotonic_decreasing
    assert ranking["rank p2p"].is_monotonic_increasing
    top_max_abs = ranking.loc[ranking["rank max_abs"] == 1, "error_type"].tolist()
    assert top_max_abs == [mean_abs["s_te_max_abs_arcsec_per_um"].idxmax()]
    assert ranking["kinks max_abs/p2p"].str.endswith(f"of {len(scenario.local.magnitudes_um)}").all()


def test_sobol_ranking_follows_the_total_indices(tables):
    indices = tables[1]
    ranking = sobol_ranking(indices)
    assert list(ranking.columns) == ["error_type", "rank p2p", "rank max_abs", "st te_max_abs", "s1 te_max_abs",
                                     "st te_p2p", "s1 te_p2p"]
    p2p = indices[indices["metric"] == "te_p2p"].set_index("error_type")
    max_abs = indices[indices["metric"] == "te_max_abs"].set_index("error_type")
    assert ranking.loc[0, "error_type"] == p2p["st"].idxmax() == "cam_eccentricity"
    assert ranking["st te_p2p"].is_monotonic_decreasing
    assert ranking.loc[ranking["rank max_abs"] == 1, "error_type"].tolist() == [max_abs["st"].idxmax()]
    np.testing.assert_allclose(ranking["s1 te_max_abs"], max_abs.loc[ranking["error_type"], "s1"])


def test_report_names_every_error_type_and_both_metrics(scenario, tables):
    text = scenario_report(scenario, *tables, plots=["plots/sobol_ranking.png"])
    assert text.startswith(f"# Tolerance study `{scenario.name}`\n") and text.endswith("\n")
    assert f"Scenario hash `{scenario.hash()}`; 3 error types" in text
    for type_id in scenario.error_types:
        # a row in each ranking, one per metric in the linear-vs-Sobol' table
        assert text.count(f"| {type_id} |") == 1 + 1 + 2, type_id
    for metric in ("te_max_abs", "te_p2p"):
        assert f"| {metric} |" in text and f"st {metric}" in text and f"S {metric} (arcsec/um)" in text
    for heading in ("## Local sensitivity ranking", "## Global (Sobol') ranking",
                    "## Linearised variance shares vs Sobol'", "## Monte Carlo against the specification",
                    "## Plots"):
        assert heading in text
    assert "![sobol_ranking](plots/sobol_ranking.png)" in text
    assert "## Plots" not in scenario_report(scenario, *tables)


def test_refuses_tables_without_the_schema_columns(scenario, tables):
    local, indices, linear, summary = tables
    with pytest.raises(ValueError, match="s_te_p2p_arcsec_per_um"):
        local_ranking(local.drop(columns="s_te_p2p_arcsec_per_um"))
    with pytest.raises(ValueError, match="te_p2p"):
        sobol_ranking(indices[indices["metric"] == "te_max_abs"])
    with pytest.raises(ValueError, match="yield_pct"):
        scenario_report(scenario, local, indices, linear, summary.drop(columns="yield_pct"))


def test_write_report_is_atomic(tmp_path, monkeypatch):
    path = write_report(tmp_path / "sub" / "report.md", "# a\n")
    assert path.read_text() == "# a\n" and os.listdir(path.parent) == ["report.md"]

    def broken(*args):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(OSError, match="disk full"):
        write_report(path, "# b\n")
    assert path.read_text() == "# a\n" and os.listdir(path.parent) == ["report.md"]
    with pytest.raises(ValueError, match="str"):
        write_report(tmp_path / "x.md", pd.DataFrame())
