"""Five-point local sensitivity sweeps, end to end at a coarse resolution."""

import doctest

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel import run_metrics
from rvmodel.study import local
from rvmodel.study.catalogue import combine_errors, pattern_error_set, pattern_errors
from rvmodel.study.local import LOCAL_COLUMNS, local_sensitivity, local_sensitivity_nominal
from rvmodel.study.runner import evaluate_error_sets
from rvmodel.metrics import ARCSEC_PER_RAD

URAD_PER_ARCSEC = 1e6 / ARCSEC_PER_RAD


@pytest.fixture(scope="module")
def scenario():
    return small_scenario(error_types={k: PATTERN_TYPES[k] for k in ("cam_eccentricity", "cam_bore_clearance")})


@pytest.fixture(scope="module")
def table(scenario):
    return local_sensitivity(scenario)


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(local)
    assert attempted > 0 and failures == 0


def test_table_layout(table, scenario):
    assert list(table.columns) == LOCAL_COLUMNS
    expected = [(t, e) for t in scenario.error_types for e in (2.0, 6.0)]
    expected += [("nominal:" + t, 5.0) for t in scenario.error_types]
    assert list(zip(table["error_type"], table["magnitude_um"])) == expected
    np.testing.assert_allclose(table["step_um"], 0.05 * table["magnitude_um"])
    assert table["reliable_te_max_abs"].dtype == bool and table["reliable_te_p2p"].dtype == bool
    for metric in ("te_max_abs", "te_p2p"):
        np.testing.assert_allclose(table[f"s_{metric}_urad_per_um"],
                                   table[f"s_{metric}_arcsec_per_um"] * URAD_PER_ARCSEC, rtol=1e-6, atol=1e-9)


def test_values_and_slopes_match_direct_runs(table, scenario):
    kwargs = scenario.simulation_kwargs()
    row = table[(table["error_type"] == "cam_eccentricity") & (table["magnitude_um"] == 6.0)].iloc[0]
    at = run_metrics(pattern_error_set("cam_eccentricity", 6.0), **kwargs)
    assert row["te_max_abs_arcsec"] == pytest.approx(at["te_max_abs_arcsec"], rel=1e-12)
    assert row["te_p2p_arcsec"] == pytest.approx(at["te_p2p_arcsec"], rel=1e-12)
    h = 0.3
    plus = run_metrics(pattern_error_set("cam_eccentricity", 6.0 + h), **kwargs)
    minus = run_metrics(pattern_error_set("cam_eccentricity", 6.0 - h), **kwargs)
    central = (plus["te_p2p_arcsec"] - minus["te_p2p_arcsec"]) / (2 * h)
    assert row["s_te_p2p_arcsec_per_um"] == pytest.approx(central, rel=0.05)
    assert row["s_te_p2p_arcsec_per_um"] > 0  # a larger cam error gives a larger p2p TE


def test_nominal_rows_share_the_nominal_set(table, scenario):
    nominal = table[table["error_type"].str.startswith("nominal:")]
    assert nominal["te_max_abs_arcsec"].nunique() == 1
    errors = combine_errors(*(pattern_errors(t, 5.0) for t in scenario.error_types))
    direct = run_metrics(errors, **scenario.simulation_kwargs())
    assert nominal["te_max_abs_arcsec"].iloc[0] == pytest.approx(direct["te_max_abs_arcsec"], rel=1e-12)
    only = local_sensitivity_nominal(scenario)
    pd.testing.assert_frame_equal(only, nominal.reset_index(drop=True))


def test_zero_nominal_uses_the_half_width_as_step():
    scenario = small_scenario(error_types={
        "cam_eccentricity": PATTERN_TYPES["cam_eccentricity"],
        "pin_radial": {"mode": "pattern", "distribution": {"kind": "normal", "mean": 0.0, "sd": 1.0}}})
    table = local_sensitivity_nominal(scenario)
    pin = table[table["error_type"] == "nominal:pin_radial"].iloc[0]
    assert pin["magnitude_um"] == 0.0 and pin["step_um"] == pytest.approx(0.05 * 3.0)


def test_parallel_runs_give_identical_tables(table, scenario):
    pd.testing.assert_frame_equal(local_sensitivity(scenario, n_jobs=2), table)


def test_kink_is_flagged(monkeypatch, scenario):
    """A fake model with a kink at e = 6 um in max |TE| (two peaks swapping) and a smooth p2p."""
    def fake(error_sets, scenario, n_jobs=1, progress=False, simulation_kwargs=None):
        e = np.array([s.cam_eccentricity[0, 0] * 1e6 for s in error_sets])
        max_abs = np.maximum(2.0 * e, 18.0 - e)
        p2p = 0.1 * e**2
        return pd.DataFrame({"te_max_abs_arcsec": max_abs, "te_p2p_arcsec": p2p,
                             "te_max_abs_urad": max_abs * URAD_PER_ARCSEC, "te_p2p_urad": p2p * URAD_PER_ARCSEC,
                             "newton_iterations_max": 3, "failure_message": "",
                             "time_steps_per_crank_rev": simulation_kwargs["steps_per_crank_rev"]})

    monkeypatch.setattr(local, "evaluate_error_sets", fake)
    only_cam = small_scenario(error_types={"cam_eccentricity": PATTERN_TYPES["cam_eccentricity"],
                                           "carrier_hole": PATTERN_TYPES["carrier_hole"]},
                              local={"magnitudes_um": [2.0, 6.0], "nominal": False})
    table = local_sensitivity(only_cam).set_index(["error_type", "magnitude_um"])
    assert table.loc[("cam_eccentricity", 2.0), "reliable_te_max_abs"]
    assert table.loc[("cam_eccentricity", 2.0), "s_te_max_abs_arcsec_per_um"] == pytest.approx(-1.0)
    assert not table.loc[("cam_eccentricity", 6.0), "reliable_te_max_abs"]
    assert table.loc[("cam_eccentricity", 6.0), "reliable_te_p2p"]
    assert table.loc[("cam_eccentricity", 6.0), "s_te_p2p_arcsec_per_um"] == pytest.approx(1.2)


def test_a_stencil_runs_at_one_time_step(monkeypatch):
    """A fake dynamic model whose resolution check refines runs above e = 2.05 um
    (to 4 x the steps), and whose metric carries an offset of 1 arcsec at the refined
    time step: a stencil straddling 2.05 um would see that offset as a slope."""
    calls = []

    def fake(error_sets, scenario, n_jobs=1, progress=False, simulation_kwargs=None):
        e = np.array([s.cam_eccentricity[0, 0] * 1e6 for s in error_sets])
        steps = simulation_kwargs["steps_per_crank_rev"]
        halvings = simulation_kwargs.get("min_refinements", np.where(e > 2.05, 2, 0))
        calls.append(dict(e=e, fixed=simulation_kwargs.get("min_refinements")))
        te = 3.0 * e + np.where(halvings > 0, 1.0, 0.0)
        return pd.DataFrame({"te_max_abs_arcsec": te, "te_p2p_arcsec": te, "te_max_abs_urad": te * URAD_PER_ARCSEC,
                             "te_p2p_urad": te * URAD_PER_ARCSEC, "newton_iterations_max": 3, "failure_message": "",
                             "time_steps_per_crank_rev": steps * 2 ** np.broadcast_to(halvings, e.shape)})

    monkeypatch.setattr(local, "evaluate_error_sets", fake)
    only_cam = small_scenario(error_types={"cam_eccentricity": PATTERN_TYPES["cam_eccentricity"],
                                           "carrier_hole": PATTERN_TYPES["carrier_hole"]},
                              local={"magnitudes_um": [1.0, 2.0], "nominal": False})
    table = local_sensitivity(only_cam).set_index(["error_type", "magnitude_um"])
    # the stencil at 2 um spans 1.8..2.2 um: its points below 2.05 um were run again, refined
    assert len(calls) == 2 and calls[1]["fixed"] == 2
    assert np.all((calls[1]["e"] > 1.75) & (calls[1]["e"] <= 2.05))
    for e in (1.0, 2.0):
        assert table.loc[("cam_eccentricity", e), "s_te_p2p_arcsec_per_um"] == pytest.approx(3.0)
        assert table.loc[("cam_eccentricity", e), "reliable_te_p2p"]


def test_runner_rejects_bad_n_jobs(scenario):
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="n_jobs"):
            evaluate_error_sets([pattern_error_set("cam_eccentricity", 1.0)], scenario, n_jobs=bad)


def test_local_study_can_run_at_its_own_resolution():
    """local.steps_per_crank_rev changes the resolution of the stencil runs only."""
    from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
    from rvmodel.study.local import local_sensitivity
    base = {**EXAMPLE_SCENARIO, "solver": {"name": "quasistatic", "steps_per_crank_rev": 8},
            "error_types": {"cam_eccentricity": EXAMPLE_SCENARIO["error_types"]["cam_eccentricity"]}}
    coarse = Scenario.from_dict({**base, "local": {"magnitudes_um": [2.0], "nominal": False}})
    finer = Scenario.from_dict({**base, "local": {"magnitudes_um": [2.0], "nominal": False, "steps_per_crank_rev": 16}})
    assert finer.simulation_kwargs()["steps_per_crank_rev"] == 8
    assert finer.local_simulation_kwargs()["steps_per_crank_rev"] == 16
    assert Scenario.from_dict(finer.to_dict()).local.steps_per_crank_rev == 16
    a = local_sensitivity(coarse)["te_p2p_arcsec"].iloc[0]
    b = local_sensitivity(finer)["te_p2p_arcsec"].iloc[0]
    from rvmodel import simulate, te_metrics
    from rvmodel.study.catalogue import pattern_error_set
    expected = te_metrics(simulate(pattern_error_set("cam_eccentricity", 2.0), steps_per_crank_rev=16).te)
    assert b == pytest.approx(expected["te_p2p_arcsec"], rel=1e-12)
    assert a != b
