"""A run that fails numerically: marked in its rows, handled by every analysis, listed by the report.

One run of each design (and one run of a local stencil) is made to fail as a run
that does not converge does (tests/failure_hook), on a tiny coarse scenario; the
analyses then finish, each with the failure explicit, never a silent NaN.
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel.io import schemas
from rvmodel.study.catalogue import combine_errors, pattern_errors
from rvmodel.study.design import row_error_set, sample_design
from rvmodel.study.globalsa import linear_vs_sobol, saltelli_refusal, sobol_indices
from rvmodel.study.local import local_sensitivity
from rvmodel.study.montecarlo import limit_yields, monte_carlo_summary
from rvmodel.study.report import failed_runs_table, scenario_report
from rvmodel.study.runner import FAILURE_MESSAGE, evaluate_design
from rvmodel.methods.stencil import five_point_points

_spec = importlib.util.spec_from_file_location("failure_hook", Path(__file__).parent / "failure_hook" / "sitecustomize.py")
failure_hook = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(failure_hook)

MC_FAILED, SOBOL_FAILED = 5, 7   # the rows made to fail


@pytest.fixture(scope="module")
def scenario():
    return small_scenario(error_types=PATTERN_TYPES, sobol={"n_base": 8, "n_resamples": 20},
                          montecarlo={"n_samples": 16}, local={"magnitudes_um": [2.0, 6.0], "nominal": True},
                          limits={"te_p2p_arcsec": {"max": 30.0}})


@pytest.fixture(scope="module")
def studies(scenario):
    """The designs, their runs and the local table, with one run of each failed."""
    mc_design, sobol_design = sample_design(scenario, "montecarlo"), sample_design(scenario, "sobol")
    inputs = [c for c in mc_design.columns if c != "sample_id"]
    targets = [row_error_set(scenario, dict(zip(inputs, mc_design[inputs].iloc[MC_FAILED]))),
               row_error_set(scenario, dict(zip(inputs, sobol_design[inputs].iloc[SOBOL_FAILED]))),
               # the +h point of the stencil of cam_eccentricity at 6 um
               combine_errors(pattern_errors("cam_eccentricity", 6.0 + five_point_points(6.0, 0.05)[1],
                                             scenario.cam_phases_deg))]
    with pytest.MonkeyPatch.context() as monkeypatch:
        failure_hook.make_runs_fail(monkeypatch, targets)
        with pytest.warns(RuntimeWarning, match="model runs failed"):
            mc = evaluate_design(scenario, mc_design)
        with pytest.warns(RuntimeWarning, match="model runs failed"):
            sobol = evaluate_design(scenario, sobol_design)
        with pytest.warns(RuntimeWarning, match="model runs failed"):
            local = local_sensitivity(scenario)
    return {"montecarlo": (mc_design, mc), "sobol": (sobol_design, sobol), "local": local}


def test_a_failed_run_is_marked_in_its_row(studies):
    _, results = studies["montecarlo"]
    failed = results.iloc[MC_FAILED]
    assert math.isnan(failed["te_p2p_arcsec"]) and failed["newton_iterations_max"] == -1
    assert failed[FAILURE_MESSAGE].startswith("ConvergenceError: quasistatic solver: Newton failed at step 3")
    others = results.drop(index=MC_FAILED)
    assert (others[FAILURE_MESSAGE] == "").all() and np.isfinite(others["te_p2p_arcsec"]).all()


def test_monte_carlo_counts_a_failed_run_out_of_spec_and_leaves_it_out_of_the_spread(scenario, studies):
    _, results = studies["montecarlo"]
    summary = monte_carlo_summary(scenario, results).set_index("metric")
    converged = results["te_p2p_arcsec"].drop(index=MC_FAILED).to_numpy()
    limit = scenario.limits["te_p2p_arcsec"].upper
    p2p = summary.loc["te_p2p"]
    assert p2p["n_samples"] == 16 and p2p["n_failed_runs"] == 1
    assert p2p["mean_arcsec"] == pytest.approx(converged.mean(), rel=1e-12)
    assert p2p["yield_pct"] == pytest.approx(100.0 * np.sum(converged <= limit) / 16, rel=1e-12)
    yields = limit_yields(scenario, results).set_index("metric")
    assert (yields["n_failed_runs"] == 1).all() and (yields["n_samples"] == 16).all()
    assert yields.loc["te_p2p_arcsec", "n_out_of_spec"] == 1 + np.sum(converged > limit)
    assert np.isfinite(yields.loc["te_p2p_arcsec", "cpk"])


def test_a_local_stencil_with_a_failed_run_is_flagged_and_the_others_kept(studies):
    local = studies["local"]
    broken = local[local["n_failed_runs"] > 0]
    assert broken[["error_type", "magnitude_um"]].values.tolist() == [["cam_eccentricity", 6.0]]
    row = broken.iloc[0]
    assert math.isnan(row["s_te_p2p_arcsec_per_um"]) and not row["reliable_te_p2p"]
    assert row["failure_message"].startswith("ConvergenceError:")
    good = local[local["n_failed_runs"] == 0]
    assert np.isfinite(good["s_te_p2p_arcsec_per_um"]).all() and (good["failure_message"] == "").all()


def test_sobol_is_refused_with_its_reason_and_the_report_lists_every_failure(scenario, studies, tmp_path):
    design, results = studies["sobol"]
    refusal = saltelli_refusal(design, results)
    assert refusal.startswith("Sobol' indices not computed: 1 of the 40 runs") and f"sample_id {SOBOL_FAILED})" in refusal
    with pytest.warns(RuntimeWarning, match="Sobol' indices not computed"):
        indices, convergence = sobol_indices(scenario, design, results)
    assert len(indices) == 6 and indices[["s1", "st"]].isna().all().all() and convergence.empty
    local = studies["local"]
    linear = linear_vs_sobol(scenario, local, indices)
    assert linear["sobol_share_pct"].isna().all() and not linear["disagree"].any()
    mc_design, mc = studies["montecarlo"]
    summary = monte_carlo_summary(scenario, mc, local_table=local)
    # every table is written with its schema (NaN indices, string messages)
    for table, schema in ((results, schemas.RESULTS_SCHEMA(scenario)), (local, schemas.LOCAL_SCHEMA(scenario)),
                          (indices, schemas.SOBOL_SCHEMA), (convergence, schemas.CONVERGENCE_SCHEMA),
                          (linear, schemas.LINEAR_VS_SOBOL_SCHEMA), (summary, schemas.MONTE_CARLO_SCHEMA),
                          (limit_yields(scenario, mc), schemas.LIMIT_YIELD_SCHEMA)):
        schemas.write_analysis_table(table, tmp_path / "t.parquet", schema, scenario)

    # the figures are drawn all the same (the refusal written on the Sobol' one)
    from rvmodel.io.plots import plot_local_ranking, plot_sobol_ranking, plot_te_distribution
    for path in (plot_sobol_ranking(indices, tmp_path / "sobol.png"), plot_te_distribution(mc, scenario, tmp_path / "te.png"),
                 plot_local_ranking(local, tmp_path / "local.png", magnitude_um=6.0)):
        assert path.read_bytes()[:4] == b"\x89PNG"

    failed = failed_runs_table(scenario, {k: studies[k] for k in ("sobol", "montecarlo")}, local)
    assert failed[["design", "sample_id"]].values.tolist() == [["sobol", SOBOL_FAILED], ["montecarlo", MC_FAILED],
                                                              ["local", -1]]
    value = mc_design["cam_eccentricity_um"].iloc[MC_FAILED]
    assert f"cam_eccentricity_um={value:.3g}" in failed["magnitudes"].iloc[1]
    text = scenario_report(scenario, local, indices, linear, summary, failed_runs=failed, sobol_refusal=refusal)
    section = text[text.index("## Failed runs"):]
    assert "3 model runs failed" in section and section.count("ConvergenceError: quasistatic solver") == 3
    assert refusal in text and "cam_eccentricity at 6 um" in text


def test_the_report_says_when_no_run_failed(scenario, studies):
    design, results = studies["montecarlo"]
    clean = results.drop(index=MC_FAILED)
    assert failed_runs_table(scenario, {"montecarlo": (design, clean)}).empty
    assert saltelli_refusal(design.drop(index=MC_FAILED), clean) is None
