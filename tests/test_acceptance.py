"""The catalogue's acceptance figures as tolerance metrics (a scenario's acceptance section):
the runner's columns, the local slopes, the Monte Carlo yields and the report's ranking."""

import numpy as np
import pandas as pd
import pytest

from rvmodel.simulation import torsion_metrics
from rvmodel.study.catalogue import pattern_error_set
from rvmodel.study.local import ACCEPTANCE_LOCAL_COLUMNS, LOCAL_COLUMNS, local_sensitivity
from rvmodel.study.montecarlo import acceptance_summary, limit_yields
from rvmodel.study.report import acceptance_ranking
from rvmodel.study.runner import ACCEPTANCE_METRICS, RESULT_METRICS, evaluate_error_sets
from rvmodel.study.scenario import Scenario

CLEARANCES = ("cam_bore_clearance", "crank_hole_clearance", "sun_planet_backlash")
UNIFORM = {"kind": "uniform", "low": 0.0, "high": 4.0}


def _scenario(**changes) -> Scenario:
    data = {"name": "acceptance_test", "error_types": {t: {"distribution": UNIFORM} for t in CLEARANCES},
            "solver": {"steps_per_crank_rev": 8}, "spec_metric": "te_p2p", "spec_limit_arcsec": 60.0,
            "acceptance": {"points_per_quarter": 4}, "local": {"magnitudes_um": [2.0], "nominal": False},
            "limits": {"lost_motion_arcmin": {"max": 0.5}}}
    return Scenario.from_dict({**data, **changes})


def test_the_runner_gives_rvmodel_torsions_figures_for_the_same_error_set():
    scenario = _scenario()
    sets = [pattern_error_set("crank_hole_clearance", 3.0), pattern_error_set("cam_bore_clearance", 1.0)]
    table = evaluate_error_sets(sets, scenario)
    assert list(table.columns[1:len(RESULT_METRICS) + 3]) == [*RESULT_METRICS, *ACCEPTANCE_METRICS]
    kwargs = scenario.simulation_kwargs()
    for row, errors in zip(table.itertuples(), sets):
        figures = torsion_metrics(errors, kwargs["parameters"], kwargs["operating"], scenario.acceptance)
        for name in ACCEPTANCE_METRICS:
            assert getattr(row, name) == figures[name]   # exactly: the same test, the same numbers
    # without the section the runs are TE only
    te_only = evaluate_error_sets(sets[:1], _scenario(acceptance=None, limits={}))
    assert not set(ACCEPTANCE_METRICS) & set(te_only.columns)


def test_lost_motion_grows_with_each_clearance_in_the_local_table():
    table = local_sensitivity(_scenario())
    assert list(table.columns) == LOCAL_COLUMNS + ACCEPTANCE_LOCAL_COLUMNS
    slopes = table.set_index("error_type")["s_lost_motion_arcmin_per_um"]
    for clearance in CLEARANCES:
        assert slopes[clearance] > 1e-3, clearance
    # the crank bearings' clearance: +-delta / R_dc at the carrier, twice over the +-3 % span
    from rvmodel import RVGeometry
    from rvmodel.metrics import ARCMIN_PER_RAD
    hand = 2 * 1e-6 / RVGeometry().crank_axis_radius * ARCMIN_PER_RAD
    assert slopes["crank_hole_clearance"] == pytest.approx(hand, rel=0.1)
    assert table["reliable_lost_motion"].dtype == bool


def test_monte_carlo_limit_on_lost_motion_gives_per_limit_and_joint_yields():
    scenario = _scenario(limits={"lost_motion_arcmin": {"max": 0.5},
                                 "torsional_rigidity_n_m_per_arcmin": {"min": 400.0}})
    results = pd.DataFrame({"te_p2p_arcsec": [10.0, 70.0, 20.0, 30.0],
                            "lost_motion_arcmin": [0.2, 0.3, 0.6, 0.4],
                            "torsional_rigidity_n_m_per_arcmin": [450.0, 450.0, 450.0, 390.0]})
    yields = limit_yields(scenario, results).set_index("metric")
    assert yields.loc["lost_motion_arcmin", "n_out_of_spec"] == 1
    assert yields.loc["lost_motion_arcmin", "yield_pct"] == 75.0
    assert yields.loc["torsional_rigidity_n_m_per_arcmin", "yield_pct"] == 75.0
    assert yields.loc["all", "yield_pct"] == 25.0   # units 1, 2 and 3 each fail one limit
    spread = acceptance_summary(scenario, results).set_index("metric")
    assert spread.loc["lost_motion_arcmin", "mean"] == pytest.approx(0.375)
    assert spread.loc["torsional_rigidity_n_m_per_arcmin", "p50"] == pytest.approx(450.0)


@pytest.mark.parametrize("change, field", [
    ({"acceptance": {"points_per_quarter": 0}}, "scenario.acceptance.points_per_quarter"),
    ({"acceptance": {"output_angle_deg": []}}, "scenario.acceptance.output_angle_deg"),
    ({"acceptance": None}, "scenario.limits.lost_motion_arcmin"),   # a metric the runs do not compute
    ({"limits": {"lost_motion_arcsec": {"max": 1.0}}}, "scenario.limits.lost_motion_arcsec"),
    ({"compliance": "stiff"}, "scenario.compliance"),
    ({"error_types": {"sun_planet_backlash": {"distribution": {"kind": "uniform", "low": -1.0, "high": 4.0}}}},
     "scenario.error_types.sun_planet_backlash.distribution.low"),
])
def test_bad_acceptance_input_names_the_field(change, field):
    with pytest.raises(ValueError) as info:
        _scenario(**change)
    assert str(info.value).startswith(field)


def test_a_negative_backlash_in_a_config_names_the_field():
    from rvmodel.simulation import SimulationConfig
    with pytest.raises(ValueError, match=r"config\.errors\.sun_planet_backlash"):
        SimulationConfig.from_dict({"errors": {"sun_planet_backlash": {"clearance_um": -2.0}}})


def test_the_report_ranks_the_tolerances_by_the_three_figures(tmp_path):
    from rvmodel.study.design import sample_design
    from rvmodel.study.globalsa import linear_vs_sobol, sobol_indices
    from rvmodel.study.montecarlo import monte_carlo_summary
    from rvmodel.study.report import scenario_report
    from rvmodel.study.runner import evaluate_design
    from rvmodel.io import plots
    types = {"cam_eccentricity": {"distribution": UNIFORM}, "cam_bore_clearance": {"distribution": UNIFORM},
             "sun_planet_backlash": {"distribution": {"kind": "uniform", "low": 0.0, "high": 20.0}}}
    scenario = _scenario(error_types=types, sobol={"n_base": 4, "n_resamples": 10}, montecarlo={"n_samples": 4},
                         local={"magnitudes_um": [2.0], "nominal": True})
    local = local_sensitivity(scenario)
    design = sample_design(scenario, "sobol")
    indices, _ = sobol_indices(scenario, design, evaluate_design(scenario, design))
    assert {"lost_motion", "torsional_rigidity"} <= set(indices["metric"])
    ranking = acceptance_ranking(local, indices)
    assert sorted(ranking["error_type"]) == sorted(types)
    assert sorted(ranking["rank lost_motion"]) == [1, 2, 3]
    runs = evaluate_design(scenario, sample_design(scenario, "montecarlo"))
    text = scenario_report(scenario, local, indices, linear_vs_sobol(scenario, local, indices),
                           monte_carlo_summary(scenario, runs, local), limit_yields=limit_yields(scenario, runs),
                           acceptance_summary=acceptance_summary(scenario, runs))
    assert "## Acceptance ranking" in text and "| lost_motion_arcmin |" in text
    assert "rank lost_motion" in text.split("## Acceptance ranking")[1]
    for name, draw in (("curves", lambda p: plots.plot_sensitivity_curves(local, p)),
                       ("sobol", lambda p: plots.plot_sobol_ranking(indices, p)),
                       ("distribution", lambda p: plots.plot_acceptance_distribution(runs, scenario, p))):
        assert draw(tmp_path / f"{name}.png").stat().st_size > 10_000, name
