"""Monte Carlo summary on a tiny coarse run, and the tables written through the schemas."""

import doctest

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel.study import montecarlo
from rvmodel.io import schemas
from rvmodel.study.design import sample_design
from rvmodel.study.local import local_sensitivity
from rvmodel.study.montecarlo import MONTE_CARLO_COLUMNS, monte_carlo_summary
from rvmodel.study.runner import evaluate_design
from rvmodel.io.tables import read_table


@pytest.fixture(scope="module")
def scenario():
    types = {"cam_eccentricity": PATTERN_TYPES["cam_eccentricity"],
             "pin_radial": {"mode": "unit", "distribution": {"kind": "normal", "mean": 0.0, "sd": 1.0}}}
    return small_scenario(error_types=types, local={"magnitudes_um": [3.0], "nominal": True})


@pytest.fixture(scope="module")
def run(scenario):
    design = sample_design(scenario, "montecarlo")
    return design, evaluate_design(scenario, design)


@pytest.fixture(scope="module")
def local_table(scenario):
    return local_sensitivity(scenario)


def test_docstring_examples_run():
    for module in (montecarlo, schemas):
        failures, attempted = doctest.testmod(module)
        assert attempted > 0 and failures == 0


def test_summary_of_a_tiny_run(scenario, run):
    _, results = run
    assert len(results) == scenario.n_montecarlo and (results["newton_iterations_max"] > 0).all()
    summary = monte_carlo_summary(scenario, results)
    assert list(summary.columns) == MONTE_CARLO_COLUMNS
    assert summary["metric"].tolist() == ["te_max_abs", "te_p2p"]
    assert summary["spec_metric"].tolist() == [True, False]
    for row in summary.itertuples():
        values = results[f"{row.metric}_arcsec"]
        assert row.mean_arcsec == pytest.approx(values.mean())
        assert row.std_arcsec == pytest.approx(values.std(ddof=1))
        assert row.p0_135_arcsec <= row.p50_arcsec <= row.p99_865_arcsec
        if not row.spec_metric:
            # the limit is set for the spec metric only
            assert np.isnan([row.spec_limit_arcsec, row.yield_pct, row.out_of_spec_ppm, row.cpk]).all()
            continue
        assert row.spec_limit_arcsec == scenario.spec_limit_arcsec
        assert row.yield_pct == pytest.approx(100 * (values <= scenario.spec_limit_arcsec).mean())
        assert row.out_of_spec_ppm == pytest.approx(1e4 * (100 - row.yield_pct))
        assert row.cpk == pytest.approx((scenario.spec_limit_arcsec - row.mean_arcsec) / (3 * row.std_arcsec))
    assert summary[["nominal_arcsec", "worst_case_arcsec", "rss_arcsec"]].isna().all().all()


def test_stacks_from_the_nominal_local_sensitivities(scenario, run, local_table):
    summary = monte_carlo_summary(scenario, run[1], local_table).set_index("metric")
    nominal_rows = local_table[local_table["error_type"].str.startswith("nominal:")].set_index("error_type")
    for metric in ("te_max_abs", "te_p2p"):
        slopes = nominal_rows[f"s_{metric}_arcsec_per_um"]
        expected = (nominal_rows[f"{metric}_arcsec"].iloc[0]
                    + abs(slopes["nominal:cam_eccentricity"]) * 5.0 + abs(slopes["nominal:pin_radial"]) * 3.0)
        assert summary.loc[metric, "worst_case_arcsec"] == pytest.approx(expected)
        sigma = np.array([10 / np.sqrt(12), 1.0])
        rss = nominal_rows[f"{metric}_arcsec"].iloc[0] + 3 * np.sqrt(np.sum((slopes.to_numpy() * sigma) ** 2))
        assert summary.loc[metric, "rss_arcsec"] == pytest.approx(rss)


def test_monte_carlo_is_deterministic(scenario, run):
    design, results = run
    again = sample_design(scenario, "montecarlo")
    pd.testing.assert_frame_equal(again, design)
    pd.testing.assert_frame_equal(evaluate_design(scenario, again), results)


def test_tables_round_trip_through_the_schemas_byte_identically(tmp_path, scenario, run, local_table):
    design, results = run
    summary = monte_carlo_summary(scenario, results, local_table)
    tables = [("design", design, schemas.DESIGN_SCHEMA(scenario), "montecarlo"),
              ("results", results, schemas.RESULTS_SCHEMA(scenario), "montecarlo"),
              ("local", local_table, schemas.LOCAL_SCHEMA(scenario), None),
              ("summary", summary, schemas.MONTE_CARLO_SCHEMA, "montecarlo")]
    for name, frame, schema, kind in tables:
        first = schemas.write_analysis_table(frame, tmp_path / f"{name}.parquet", schema, scenario, kind)
        second = schemas.write_analysis_table(frame, tmp_path / f"{name}_again.parquet", schema, scenario, kind)
        assert first.read_bytes() == second.read_bytes()
        back, metadata = read_table(first, schema)
        pd.testing.assert_frame_equal(back, frame.reset_index(drop=True), check_dtype=False)
        assert metadata["rvmodel.scenario_hash"] == scenario.hash()
        assert metadata["rvmodel.config"] == scenario.to_dict()
        assert metadata["rvmodel.seed"] == (scenario.seed_montecarlo if kind else None)
        assert "numpy" in metadata["rvmodel.versions"]


def test_limit_yields_per_limit_and_jointly():
    from rvmodel.study.montecarlo import LIMIT_YIELD_COLUMNS, limit_yields
    scenario = small_scenario(limits={"te_p2p_arcsec": {"max": 26.0}, "te_rms_arcsec": {"min": 2.0}})
    results = pd.DataFrame({"te_max_abs_arcsec": [140.0, 145.0, 155.0, 130.0, 120.0],
                            "te_p2p_arcsec": [20.0, 25.0, 30.0, 15.0, 10.0],
                            "te_rms_arcsec": [3.0, 3.0, 3.0, 1.0, 3.0]})
    table = limit_yields(scenario, results).set_index("metric")
    assert list(table.reset_index().columns) == LIMIT_YIELD_COLUMNS
    # max |TE| <= 150 (the spec limit) fails on run 2, as p2p <= 26 does; rms >= 2 fails on run 3
    assert table["n_out_of_spec"].to_dict() == {"te_max_abs_arcsec": 1, "te_p2p_arcsec": 1, "te_rms_arcsec": 1,
                                                "all": 2}
    for row in table.itertuples():
        assert row.yield_low_pct <= row.yield_pct <= row.yield_high_pct
        assert row.out_of_spec_low_ppm <= row.out_of_spec_ppm <= row.out_of_spec_high_ppm
    # lower limit: Cpk from the lower side
    rms = results["te_rms_arcsec"]
    assert table.loc["te_rms_arcsec", "cpk"] == pytest.approx((rms.mean() - 2.0) / (3 * rms.std(ddof=1)))
    assert np.isnan(table.loc["all", "cpk"])
    with pytest.raises(ValueError, match="te_rms_arcsec"):
        limit_yields(scenario, results.drop(columns="te_rms_arcsec"))
