"""Scenario validation names the bad field; the design has the right groups and is seeded."""

import copy
import doctest
import re

import numpy as np
import pandas as pd
import pytest

from rvmodel.study import scenario as scenario_module
from rvmodel.study.catalogue import unit_inputs
from rvmodel.study.design import design_problem, row_error_set, sample_design
from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario


def _with(path, value):
    data = copy.deepcopy(EXAMPLE_SCENARIO)
    *parents, last = path.split(".")
    node = data
    for key in parents:
        node = node[key]
    node[last] = value
    return data


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(scenario_module)
    assert attempted > 0 and failures == 0


def test_example_round_trips_and_hashes_stably():
    scenario = Scenario.from_dict(EXAMPLE_SCENARIO)
    again = Scenario.from_dict(scenario.to_dict())
    assert again == scenario and again.hash() == scenario.hash()
    assert len(scenario.hash()) == 16
    assert Scenario.from_dict(_with("seeds.sobol", 1)).hash() != scenario.hash()
    kwargs = scenario.simulation_kwargs()
    assert kwargs["solver"] == "quasistatic" and kwargs["steps_per_crank_rev"] == 64
    assert kwargs["operating"].load_torque == 784.0


@pytest.mark.parametrize("path, value, field", [
    ("error_types.cam_eccentricity.distribution.high", -1.0, "scenario.error_types.cam_eccentricity.distribution.high"),
    ("error_types.cam_eccentricity.mode", "random", "scenario.error_types.cam_eccentricity.mode"),
    ("error_types.cam_eccentricity.distribution", {"kind": "beta"}, "scenario.error_types.cam_eccentricity.distribution.kind"),
    ("error_types.pin_radial.distribution.sd", 0.0, "scenario.error_types.pin_radial.distribution.sd"),
    ("error_types.carrier_clearance", {"distribution": {"kind": "normal", "mean": 5, "sd": 1}},
     "scenario.error_types.carrier_clearance.distribution.kind"),
    ("error_types.cam_bore_clearance.distribution.low", -1.0, "scenario.error_types.cam_bore_clearance.distribution.low"),
    ("error_types.gear_wobble", {"distribution": {"kind": "normal", "mean": 0, "sd": 1}}, "scenario.error_types.gear_wobble"),
    ("operating.load_torque_n_m", "heavy", "scenario.operating.load_torque_n_m"),
    ("operating.output_speed_rpm", 0.0, "scenario.operating.output_speed_rpm"),
    ("operating.speed", 3.0, "scenario.operating.speed"),
    ("solver.name", "euler", "scenario.solver.name"),
    ("solver.steps_per_crank_rev", 2.5, "scenario.solver.steps_per_crank_rev"),
    ("solver.max_refinements", 2, "scenario.solver.max_refinements"),  # not for the quasi-static solver
    ("solver", {"name": "dynamic", "resolution_tolerance_arcsec": 0.0}, "scenario.solver.resolution_tolerance_arcsec"),
    ("solver", {"name": "dynamic", "numerical_damping": 0.5}, "scenario.solver.numerical_damping"),
    ("solver", {"name": "dynamic", "max_refinements": 1.5}, "scenario.solver.max_refinements"),
    ("solver", {"name": "dynamic", "run_in_revolutions": -0.1}, "scenario.solver.run_in_revolutions"),
    ("solver", {"name": "dynamic", "min_refinements": 1}, "scenario.solver.min_refinements"),
    ("seeds.sobol", -1, "scenario.seeds.sobol"),
    ("spec_limit_arcsec", "tight", "scenario.spec_limit_arcsec"),
    ("local.magnitudes_um", [1.0, 0.0], "scenario.local.magnitudes_um[1]"),
    ("local.rel_step", 0.7, "scenario.local.rel_step"),
    ("local.nominal", "yes", "scenario.local.nominal"),
    ("sobol.n_base", 100, "scenario.sobol.n_base"),
    ("sobol.conf_level", 1.5, "scenario.sobol.conf_level"),
    ("montecarlo.n_samples", 1, "scenario.montecarlo.n_samples"),
])
def test_validation_error_names_the_field(path, value, field):
    with pytest.raises(ValueError) as info:
        Scenario.from_dict(_with(path, value))
    assert str(info.value).startswith(field + ":") or str(info.value).startswith(field + " ")
    

def test_dynamic_solver_options_reach_the_runs_and_the_hash():
    """The dynamic solver's options a scenario sets go to every run (simulation_kwargs),
    round-trip, and change the scenario's hash; unset, they are left to the solver."""
    plain = Scenario.from_dict(_with("solver", {"name": "dynamic", "steps_per_crank_rev": 400}))
    assert plain.to_dict()["solver"] == {"name": "dynamic", "steps_per_crank_rev": 400}
    options = {"resolution_tolerance_arcsec": None, "max_refinements": 2, "numerical_damping": 0.1,
               "run_in_revolutions": 0.25}
    tuned = Scenario.from_dict(_with("solver", {"name": "dynamic", "steps_per_crank_rev": 400, **options}))
    assert Scenario.from_dict(tuned.to_dict()) == tuned and tuned.hash() != plain.hash()
    kwargs = tuned.simulation_kwargs()
    assert {k: kwargs[k] for k in options} == options
    assert tuned.local_simulation_kwargs()["max_refinements"] == 2


def test_the_workflow_schema_takes_the_dynamic_options():
    from pathlib import Path
    import yaml
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate
    schema = str(Path(__file__).parents[1] / "workflow" / "schemas" / "scenario.schema.yaml")
    data = _with("solver", {"name": "dynamic", "steps_per_crank_rev": 400, "resolution_tolerance_arcsec": None,
                            "max_refinements": 3, "numerical_damping": 0.05, "run_in_revolutions": 0.125})
    validate(copy.deepcopy(data), schema)
    with pytest.raises(WorkflowError, match=re.escape("ValidationError: 0.0 is not valid under any of the given "
                                                      "schemas")) as refused:
        validate(_with("solver", {"name": "dynamic", "resolution_tolerance_arcsec": 0.0}), schema)
    assert "['solver']['properties']['resolution_tolerance_arcsec']" in str(refused.value)
    assert yaml.safe_load(open(schema))["properties"]["solver"]["additionalProperties"] is False


def test_missing_required_fields_are_named():
    data = copy.deepcopy(EXAMPLE_SCENARIO)
    del data["spec_limit_arcsec"]
    with pytest.raises(ValueError, match=r"^scenario\.spec_limit_arcsec"):
        Scenario.from_dict(data)


def test_from_yaml_takes_the_file_stem_as_default_name(tmp_path):
    import yaml
    data = copy.deepcopy(EXAMPLE_SCENARIO)
    del data["name"]
    path = tmp_path / "tight_cams.yaml"
    path.write_text(yaml.safe_dump(data))
    assert Scenario.from_yaml(path).name == "tight_cams"
    with pytest.raises(ValueError, match="no such file"):
        Scenario.from_yaml(tmp_path / "absent.yaml")


def test_distribution_moments():
    scenario = Scenario.from_dict(EXAMPLE_SCENARIO)
    uniform = scenario.error_types["cam_eccentricity"].distribution
    assert uniform.nominal_um == pytest.approx(5.0) and uniform.half_width_um == pytest.approx(5.0)
    assert uniform.std_um == pytest.approx(10 / np.sqrt(12))
    normal = scenario.error_types["pin_radial"].distribution
    assert normal.half_width_um == pytest.approx(4.5) and normal.std_um == pytest.approx(1.5)
    truncated = scenario.error_types["carrier_hole"].distribution
    assert 3.0 < truncated.nominal_um < 5.0 and truncated.std_um < 3.0  # cut at 0 shifts the mean up


# -- design ----------------------------------------------------------------------------

SMALL = dict(sobol={"n_base": 8, "n_resamples": 20})


def test_unit_mode_design_has_one_group_per_error_type():
    scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, **SMALL})
    problem = design_problem(scenario)
    groups = problem["groups"]
    assert list(dict.fromkeys(groups)) == list(scenario.error_types)
    expected = ["cam_eccentricity_um", "cam_bore_clearance_um"] + unit_inputs("carrier_hole") + unit_inputs("pin_radial")
    assert problem["names"] == expected
    assert groups.count("pin_radial") == 40 and groups.count("carrier_hole") == 6
    phases = [b for n, b, d in zip(problem["names"], problem["bounds"], problem["dists"]) if n.endswith("_phase_deg")]
    assert phases == [[0.0, 360.0]] * 3

    design = sample_design(scenario, "sobol")
    assert list(design.columns) == ["sample_id"] + expected
    assert design["sample_id"].dtype == np.int64 and design["sample_id"].tolist() == list(range(len(design)))
    assert len(design) == 8 * (4 + 2)  # one Saltelli block per group, not per input
    carrier = design[[n for n in unit_inputs("carrier_hole") if n.endswith("_um")]]
    assert (carrier.to_numpy() >= 0).all() and (carrier.to_numpy() <= 10).all()


def test_montecarlo_design_is_a_plain_seeded_draw():
    scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "montecarlo": {"n_samples": 500}})
    first = sample_design(scenario, "montecarlo")
    pd.testing.assert_frame_equal(first, sample_design(scenario, "montecarlo"))
    assert len(first) == 500
    other = sample_design(scenario.replaced(seeds={"sobol": 1, "montecarlo": 99}), "montecarlo")
    assert not np.allclose(first["cam_eccentricity_um"], other["cam_eccentricity_um"])
    cam = first["cam_eccentricity_um"]
    assert cam.between(0, 10).all() and abs(cam.mean() - 5) < 0.5
    pins = first[unit_inputs("pin_radial")].to_numpy()
    assert abs(pins.std() - 1.5) < 0.1
    # independent draws: different pins are uncorrelated
    assert abs(np.corrcoef(pins[:, 0], pins[:, 1])[0, 1]) < 0.2
    with pytest.raises(ValueError, match="kind"):
        sample_design(scenario, "latin")


def test_sobol_design_is_deterministic():
    scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, **SMALL})
    pd.testing.assert_frame_equal(sample_design(scenario, "sobol"), sample_design(scenario, "sobol"))


def test_row_error_set_builds_the_combined_errors():
    scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, **SMALL})
    row = sample_design(scenario, "montecarlo").iloc[3].to_dict()
    errors = row_error_set(scenario, row)
    np.testing.assert_allclose(errors.cam_eccentricity, row["cam_eccentricity_um"] * 1e-6)
    np.testing.assert_allclose(errors.pin_radial * 1e6, [row[n] for n in unit_inputs("pin_radial")])
    np.testing.assert_allclose(errors.carrier_hole_phase[1], np.radians(row["carrier_hole_crank2_phase_deg"]))
    assert errors.disc_bore.sum() == 0.0


def test_limits_join_the_spec_limit_and_name_bad_fields():
    data = {**EXAMPLE_SCENARIO, "limits": {"te_p2p_arcsec": {"max": 60.0}, "lost_motion_arcmin": {"max": 1.0},
                                           "torsional_rigidity_n_m_per_arcmin": {"min": 117.0}}, "acceptance": {}}
    scenario = Scenario.from_dict(data)
    assert list(scenario.limits) == ["te_max_abs_arcsec", "te_p2p_arcsec", "lost_motion_arcmin",
                                     "torsional_rigidity_n_m_per_arcmin"]
    assert scenario.limits["te_max_abs_arcsec"].upper == 150.0   # spec_metric + spec_limit_arcsec
    assert scenario.limits["torsional_rigidity_n_m_per_arcmin"].lower == 117.0
    assert Scenario.from_dict(scenario.to_dict()) == scenario
    # the limits alone are enough
    alone = {k: v for k, v in data.items() if k != "spec_limit_arcsec"}
    assert list(Scenario.from_dict(alone).limits)[0] == "te_p2p_arcsec"
    for bad, field in [({"te_p2p_deg": {"max": 1.0}}, "scenario.limits.te_p2p_deg:"),
                       ({"te_p2p_arcsec": {"max": 1.0, "min": 2.0}}, "scenario.limits.te_p2p_arcsec.max:"),
                       ({"te_p2p_arcsec": {"below": 1.0}}, "scenario.limits.te_p2p_arcsec.below:"),
                       ({"te_max_abs_arcsec": {"max": 1.0}}, "scenario.limits.te_max_abs_arcsec:")]:
        with pytest.raises(ValueError) as info:
            Scenario.from_dict({**EXAMPLE_SCENARIO, "limits": bad})
        assert str(info.value).startswith(field)


@pytest.mark.parametrize("section, value, field", [
    ("allocation", {"target_yield": 1.5}, "scenario.allocation.target_yield"),
    ("allocation", {"target_yield": 0.99, "target_ppm": 10}, "scenario.allocation"),
    ("allocation", {"target_ppm": 100, "cost_weights": {"pin_pitch": 1.0}}, "scenario.allocation.cost_weights"),
    ("allocation", {"target_ppm": 100, "metrics": ["te_p2p_arcsec"]}, "scenario.allocation.metrics"),
    ("allocation", {"target_ppm": 100, "min_scale": 1.5}, "scenario.allocation.min_scale"),
    ("surrogate", {"max_degree": 0}, "scenario.surrogate.max_degree"),
    ("rare_event", {"n_samples": 2}, "scenario.rare_event.n_samples"),
])
def test_decision_sections_name_the_bad_field(section, value, field):
    with pytest.raises(ValueError) as info:
        Scenario.from_dict({**EXAMPLE_SCENARIO, section: value})
    assert str(info.value).startswith(field)


def test_decision_sections_fill_defaults_and_stay_out_of_the_hash_when_absent():
    scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "allocation": {"target_ppm": 100,
                                                                     "cost_weights": {"pin_radial": 2.0}}})
    assert scenario.allocation["target_failure_probability"] == pytest.approx(1e-4)
    assert scenario.allocation["cost_weights"] == {"cam_eccentricity": 1.0, "cam_bore_clearance": 1.0,
                                                   "carrier_hole": 1.0, "pin_radial": 2.0}
    assert scenario.allocation["metrics"] == ["te_max_abs_arcsec"]
    assert Scenario.from_dict(scenario.to_dict()) == scenario
    assert "allocation" not in Scenario.from_dict(EXAMPLE_SCENARIO).to_dict()
