"""The decision glue on a tiny coarse scenario: surrogate tables, yield at ppm, allocation."""

import doctest

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel.study import decide
from rvmodel.io import schemas
from rvmodel.study.design import sample_design
from rvmodel.study.globalsa import sobol_indices
from rvmodel.study.runner import evaluate_design
from rvmodel.io.tables import check_unit_suffixes


@pytest.fixture(scope="module")
def scenario():
    return small_scenario(error_types=PATTERN_TYPES, sobol={"n_base": 32, "n_resamples": 50},
                          montecarlo={"n_samples": 40}, limits={"te_p2p_arcsec": {"max": 30.0}},
                          surrogate={"max_degree": 3, "n_bootstrap": 20}, rare_event={"n_samples": 60},
                          allocation={"target_yield": 0.99, "n_train": 60, "n_test": 20, "n_samples": 4000,
                                      "n_verify": 40, "n_crude": 40, "metrics": ["te_p2p_arcsec"]})


@pytest.fixture(scope="module")
def runs(scenario):
    sobol_design, mc_design = sample_design(scenario, "sobol"), sample_design(scenario, "montecarlo")
    return sobol_design, evaluate_design(scenario, sobol_design), mc_design, evaluate_design(scenario, mc_design)


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(decide)
    assert attempted > 0 and failures == 0


def test_surrogate_tables(scenario, runs):
    chaoses, table = decide.fit_surrogates(scenario, *runs)
    assert list(table.columns) == decide.SURROGATE_COLUMNS
    assert table["metric"].tolist() == ["te_max_abs_arcsec", "te_p2p_arcsec"]
    assert (table["q2"] > 0.9).all() and (table["n_test"] == 40).all()
    indices, _ = sobol_indices(scenario, runs[0], runs[1])
    sobol = decide.surrogate_tables(scenario, chaoses, runs[0], runs[1], indices)
    assert list(sobol.columns) == decide.SURROGATE_SOBOL_COLUMNS and len(sobol) == 6
    assert np.all(sobol["st_low"] <= sobol["st"] + 1e-12) and np.all(sobol["st"] <= sobol["st_high"] + 1e-12)
    # corrected by the Saltelli runs the chaos was fitted on: every type, with its interval
    corrected = sobol[["st_corrected_low", "st_corrected", "st_corrected_high"]].to_numpy()
    assert np.all(np.isfinite(corrected)) and np.all(np.diff(corrected, axis=1) >= -1e-12)
    # a type kept to its main effect has ST = S1 in the chaos
    screened = sobol["screened"].to_numpy(dtype=bool)
    np.testing.assert_allclose(sobol.loc[screened, "st"], sobol.loc[screened, "s1"], rtol=1e-12)
    assert np.all(sobol.loc[~screened, "st"] > sobol.loc[~screened, "s1"])
    for name in ("surrogate", "surrogate_sobol", "rare_event", "allocation", "allocation_path"):
        check_unit_suffixes(getattr(schemas, name.upper() + "_SCHEMA"), schemas.UNITLESS[name])


def test_the_surrogate_fits_on_the_first_whole_blocks(scenario, runs):
    """fit_blocks k: the first k Saltelli base points (k x (types + 2) rows), and their results,
    whatever order the results come in; 0 (the default): every block."""
    design, results = runs[0], runs[1]
    assert decide.settings(scenario, "surrogate")["fit_blocks"] == 0
    assert decide.surrogate_training_runs(scenario, design, results)[0] is design
    fewer = small_scenario(error_types=PATTERN_TYPES, sobol={"n_base": 32, "n_resamples": 50},
                           limits={"te_p2p_arcsec": {"max": 30.0}}, surrogate={"fit_blocks": 8})
    part, part_results = decide.surrogate_training_runs(fewer, design, results.iloc[::-1])
    assert part["sample_id"].tolist() == design["sample_id"].tolist()[:8 * (len(PATTERN_TYPES) + 2)]
    assert sorted(part_results["sample_id"]) == part["sample_id"].tolist()
    with pytest.raises(ValueError, match="scenario.surrogate.fit_blocks"):
        small_scenario(error_types=PATTERN_TYPES, limits={"te_p2p_arcsec": {"max": 30.0}}, surrogate={"fit_blocks": -1})


def test_rare_event_yield_beside_the_crude_estimate(scenario, runs):
    chaoses, _ = decide.fit_surrogates(scenario, *runs)
    table = decide.rare_event_yield(scenario, chaoses, runs[3])
    assert list(table.columns) == decide.RARE_EVENT_COLUMNS
    assert table["metric"].tolist() == ["te_max_abs_arcsec", "te_p2p_arcsec", "all"]
    joint = table.iloc[-1]
    assert joint["probability"] >= table["probability"].iloc[:-1].max() - 1e-12
    assert (table["out_of_spec_low_ppm"] <= table["out_of_spec_ppm"]).all()
    assert (table["crude_n_runs"] == 40).all()


def test_allocation_meets_its_target_on_the_surrogate(scenario):
    design = decide.allocation_design(scenario)
    widths = np.array(decide.current_widths_um(scenario))
    assert len(design) == 80
    results = evaluate_design(scenario, design)
    table, path, surrogate_table, summary = decide.allocate_tolerances(scenario, design, results)
    assert list(table.columns) == decide.ALLOCATION_COLUMNS
    np.testing.assert_allclose(table["current_width_um"], widths)
    assert np.all((table["scale"] >= 0.25 - 1e-9) & (table["scale"] <= 2.0 + 1e-9))
    assert summary["feasible"] and summary["predicted_yield_smoothed"] >= 0.99 - 1e-4
    assert summary["converged"] and "optimum found" in summary["message"]
    assert 1 <= len(summary["iterations"]) <= 3 and all(n > 0 for n in summary["iterations"])
    assert path["relative_cost"].iloc[0] == 1.0 and len(path) >= 2
    assert summary["verified_yield_low"] <= summary["verified_yield"] <= summary["verified_yield_high"]
    # every round verified; the answer is the last, corrected only while verified below the target
    rounds = summary["rounds"]
    assert len(rounds) == len(summary["iterations"]) and 1 <= len(rounds) <= 3
    assert rounds[-1]["verified_yield"] == summary["verified_yield"]
    assert all(r["verified_yield"] < summary["target_yield"] for r in rounds[:-1])
    assert summary["verified_estimate_meets_target"] == (summary["verified_yield"] >= 0.99 - 1e-3 * 0.01)
    assert summary["verified_too_noisy_to_correct"] == (not summary["verified_estimate_meets_target"]
                                                        and not rounds[-1]["verified_cov"] <= 0.5)
    # the crude check: the verification's runs drawn from the input density (about n_crude of
    # n_verify + n_crude), alone, with their exact interval
    assert summary["verified_runs"] == 80 and 20 <= summary["crude_runs"] <= 60
    assert 0 <= summary["crude_out_of_spec"] <= summary["crude_runs"]
    assert summary["crude_yield_low"] <= summary["crude_yield"] == 1 - summary["crude_out_of_spec"] / summary[
        "crude_runs"]
    assert summary["crude_consistent"] == (summary["verified_yield_low"] <= summary["crude_yield_high"]
                                           and summary["crude_yield_low"] <= summary["verified_yield_high"])
    sections = decide.report_sections(scenario, surrogate_table, None, None, table, summary)
    assert f"Crude check (the verification's {summary['crude_runs']} runs drawn" in sections[1]
    # an estimate below the target but too noisy to correct on says so
    noisy = {**summary, "verified_estimate_meets_target": False, "verified_too_noisy_to_correct": True,
             "verified_cov": 0.9}
    text = decide.report_sections(scenario, surrogate_table, None, None, table, noisy)[1]
    assert "is above 0.5: too noisy to correct the widths on" in text
    assert [s.splitlines()[0] for s in sections] == ["## Surrogate (polynomial chaos)", "## Tolerance allocation"]
    assert f"Target yield {summary['target_yield']:.6g}" in sections[1]


def test_the_surrogate_error_smooths_each_unit_over_its_test_rmse():
    """With ``surrogate_error``, a unit's pass/fail is smoothed over the surrogate's test RMSE
    (relative to the limit): mean Phi(margin / e) is the fraction of units whose true value,
    the surrogate's plus a normal error of that RMSE, fails; without it, over 0.5 % only."""
    from scipy.stats import norm
    from rvmodel.methods.allocation import smoothed_probability
    from rvmodel.study.scenario import Limit
    limits = {"te_p2p_arcsec": Limit("te_p2p_arcsec", upper=60.0),
              "te_max_abs_arcsec": Limit("te_max_abs_arcsec", 5.0, 40.0)}
    table = pd.DataFrame({"metric": ["te_max_abs_arcsec", "te_p2p_arcsec"], "rmse": [0.1, 6.0]})
    np.testing.assert_allclose(decide._error_bandwidths(limits, table, True), [0.1, max(0.005, 0.1 / 5.0)])
    np.testing.assert_allclose(decide._error_bandwidths(limits, table, False), [0.005, 0.005])
    # the smoothed probability is that of the surrogate's value plus its error
    rng = np.random.default_rng(4)
    predicted = rng.normal(45.0, 6.0, 4000)
    margins = decide.limit_margins({"te_p2p_arcsec": limits["te_p2p_arcsec"]}, {"te_p2p_arcsec": predicted})
    smoothed = smoothed_probability(margins / 0.1, 1.0)
    true = predicted[:, None] + rng.normal(0.0, 6.0, (predicted.size, 200))
    assert smoothed == pytest.approx(np.mean(true > 60.0), rel=0.02)
    assert smoothed == pytest.approx(np.mean(norm.sf((60.0 - predicted) / 6.0)), rel=1e-12)
    assert smoothed > 2 * np.mean(predicted > 60.0)


@pytest.mark.parametrize("key, value", [("max_corrections", -1), ("max_corrections", 1.5), ("surrogate_error", "yes")])
def test_a_bad_allocation_key_is_refused_naming_it(key, value):
    with pytest.raises(ValueError, match=f"scenario.allocation.{key}"):
        small_scenario(error_types=PATTERN_TYPES, limits={"te_p2p_arcsec": {"max": 30.0}},
                       allocation={"target_yield": 0.99, key: value})


def test_the_importance_sample_also_aims_where_the_surrogate_may_err(monkeypatch):
    """A surrogate blind to 85 % of one input's effect puts its design point off the true
    one; centred there alone, a sample of 400 typically underestimates the failure probability
    (an unbiased estimate, skewed: its rare large weights fall where the surrogate does not
    look), and with the centre of the limit lowered by two of the surrogate's errors it does
    not (the median of 20 samples; a linear model, P exact)."""
    from scipy.stats import norm
    from rvmodel.study.scenario import Limit
    upper = 4.2
    limits = {"te_p2p_arcsec": Limit("te_p2p_arcsec", upper=upper)}
    monkeypatch.setattr(decide, "input_marginals", lambda scenario: ([norm(), norm()], None))
    monkeypatch.setattr(decide, "_surrogate_margins", lambda chaoses, limits, x: decide.limit_margins(
        limits, {"te_p2p_arcsec": x[:, 0] + 0.15 * x[:, 1]}))
    monkeypatch.setattr(decide, "_run_true_model", lambda scenario, x, n_jobs: pd.DataFrame(
        {"te_p2p_arcsec": x[:, 0] + x[:, 1]}))
    exact = norm.sf(upper / np.sqrt(2.0))
    error = np.array([0.85 / upper])   # the surrogate's error, std(0.85 x_1), relative to the limit

    def typical(errors):
        return np.median([decide._sampled_yield(None, None, limits, 400, seed, 1, 0.95, errors)[1].probability[-1]
                          for seed in range(20)])

    assert typical(None) < 0.85 * exact
    assert typical(error) == pytest.approx(exact, rel=0.1)
