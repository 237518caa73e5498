"""Sobol' indices per error type, end to end on a tiny coarse design."""

import doctest

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel.study import globalsa
from rvmodel.study.design import sample_design
from rvmodel.study.globalsa import (CONVERGENCE_COLUMNS, INDEX_COLUMNS, LINEAR_VS_SOBOL_COLUMNS, linear_vs_sobol,
                                       sobol_indices, sobol_second_order)
from rvmodel.study.local import local_sensitivity
from rvmodel.study.runner import evaluate_design


@pytest.fixture(scope="module")
def scenario():
    return small_scenario(error_types=PATTERN_TYPES)


@pytest.fixture(scope="module")
def run(scenario):
    design = sample_design(scenario, "sobol")
    return design, evaluate_design(scenario, design)


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(globalsa)
    assert attempted > 0 and failures == 0


def test_indices_layout_and_convergence(scenario, run):
    design, results = run
    indices, convergence = sobol_indices(scenario, design, results)
    assert list(indices.columns) == INDEX_COLUMNS and list(convergence.columns) == CONVERGENCE_COLUMNS
    assert list(zip(indices["metric"], indices["error_type"])) == [
        (m, t) for m in ("te_max_abs", "te_p2p") for t in PATTERN_TYPES]
    assert sorted(convergence["n_base"].unique()) == [4, 8, 16]
    full = convergence[convergence["n_base"] == 16].drop(columns="n_base").reset_index(drop=True)
    pd.testing.assert_frame_equal(full, indices)
    assert (indices["s1_conf"] >= 0).all() and (indices["st_conf"] >= 0).all()


def test_ranking_follows_the_physics(scenario, run):
    """Over 0..10 um the cam error moves the p2p TE hundreds of times more than a carrier hole does."""
    indices, _ = sobol_indices(scenario, *run)
    p2p = indices[indices["metric"] == "te_p2p"].set_index("error_type")
    assert p2p.loc["cam_eccentricity", "st"] > 0.5
    assert p2p.loc["carrier_hole", "st"] < 0.1


def test_same_seed_same_numbers(scenario, run):
    design, results = run
    again = sample_design(scenario, "sobol")  # sampled again, and every run made again
    pd.testing.assert_frame_equal(again, design)
    rerun = evaluate_design(scenario, again)
    assert rerun is not results
    pd.testing.assert_frame_equal(rerun, results)
    first, _ = sobol_indices(scenario, design, results)
    second, _ = sobol_indices(scenario, again, rerun)
    pd.testing.assert_frame_equal(first, second)
    other = scenario.replaced(seeds={"sobol": scenario.seed_sobol + 1, "montecarlo": 1})
    assert not np.allclose(sample_design(other, "sobol")["cam_eccentricity_um"], design["cam_eccentricity_um"])


def test_unit_mode_gives_one_index_per_type():
    scenario = small_scenario(
        error_types={"cam_eccentricity": PATTERN_TYPES["cam_eccentricity"],
                     "carrier_hole": {"mode": "unit", "distribution": {"kind": "uniform", "low": 0.0, "high": 5.0}}},
        sobol={"n_base": 8, "n_resamples": 20})
    design = sample_design(scenario, "sobol")
    assert design.shape == (8 * 4, 1 + 1 + 6)
    indices, _ = sobol_indices(scenario, design, evaluate_design(scenario, design))
    assert indices["error_type"].tolist() == ["cam_eccentricity", "carrier_hole"] * 2


def test_refuses_a_monte_carlo_design_and_failed_runs(scenario, run):
    design, results = run
    mc = sample_design(scenario, "montecarlo")
    with pytest.raises(ValueError, match="design"):
        sobol_indices(scenario, mc, results)
    # a failed run (NaN metrics, run record -1): the analysis is refused, not crashed
    broken = results.copy()
    broken.loc[3, ["te_max_abs_arcsec", "te_p2p_arcsec"]] = np.nan
    broken.loc[3, ["newton_iterations_max", "time_steps_per_crank_rev"]] = -1
    with pytest.warns(RuntimeWarning, match=r"1 of the 80 runs of the Saltelli design failed \(sample_id 3\)"):
        indices, convergence = sobol_indices(scenario, design, broken)
    assert indices[["s1", "s1_conf", "st", "st_conf"]].isna().all().all() and convergence.empty
    with pytest.raises(ValueError, match="design"):     # the refusal still checks the design
        sobol_indices(scenario, mc, broken)


def test_second_order_indices():
    scenario = small_scenario(error_types=PATTERN_TYPES, sobol={"n_base": 8, "second_order": True, "n_resamples": 20})
    design = sample_design(scenario, "sobol")
    assert len(design) == 8 * (2 * 3 + 2)
    results = evaluate_design(scenario, design)
    second = sobol_second_order(scenario, design, results)
    assert len(second) == 2 * 3 and set(second["metric"]) == {"te_max_abs", "te_p2p"}
    indices, _ = sobol_indices(scenario, design, results)
    assert len(indices) == 6
    with pytest.raises(ValueError, match="second_order"):
        sobol_second_order(small_scenario(error_types=PATTERN_TYPES), design, results)


def test_linear_vs_sobol(scenario, run):
    indices, _ = sobol_indices(scenario, *run)
    table = linear_vs_sobol(scenario, local_sensitivity(scenario), indices)
    assert list(table.columns) == LINEAR_VS_SOBOL_COLUMNS
    for metric, rows in table.groupby("metric"):
        assert rows["linear_pct"].sum() == pytest.approx(100.0)
        assert rows["sobol_share_pct"].sum() == pytest.approx(100.0)
        lin, sob = rows["linear_pct"], rows["sobol_share_pct"]
        expected = ((lin - sob).abs() > 10.0) | ((np.maximum(lin, sob) >= 2 * np.minimum(lin, sob))
                                                 & ((lin - sob).abs() >= 3.0))
        assert rows["disagree"].tolist() == expected.tolist()
    np.testing.assert_allclose(table["std_um"], 10 / np.sqrt(12))
