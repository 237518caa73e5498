"""The source study's open readings as options: each changes what it should and nothing else.

* the cam phase table (a named reading, or an explicit 2 x 3 table);
* the bearings' dead zone: circular (default) or +-delta on each axis;
* the Palmgren stiffness k = C P^0.1 read as the secant (default) or the slope.
"""

import copy
import math
import re

import numpy as np
import pytest

from rvmodel import ErrorSet, ReducerParameters, build_model, solve_quasistatic
from rvmodel.study.catalogue import (CAM_PHASE_READINGS, SECTION_6_TYPES, cam_phase_table, pattern_error_set,
                                        pattern_errors)
from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
from rvmodel.reducer.elements import ELEMENT_GROUPS, N_DOF, PALMGREN, PALMGREN_PER_AXIS
from rvmodel.reducer.parameters import ContactStiffness

from _tangent import assert_tangent_is_the_derivative

UM = 1e-6
PER_AXIS = ReducerParameters(clearance_shape="per_axis")
SLOPE = ReducerParameters(palmgren_reading="slope")


# -- cam phase table -----------------------------------------------------------------------
def test_the_named_reading_makes_disc_2_disc_1_plus_180():
    disc1, disc2 = cam_phase_table("disc2_is_disc1_plus_180")
    assert disc1 == (90.0, 0.0, 270.0)
    assert [(p + 180.0) % 360.0 for p in disc1] == list(disc2)
    # the default reading keeps the source's disc 2 and fills disc 1's third cam
    assert cam_phase_table()[1] == disc2 and cam_phase_table(missing_phase_deg=30.0)[0] == (90.0, 270.0, 30.0)


def test_the_cam_reading_changes_only_the_cam_pattern():
    table = cam_phase_table("disc2_is_disc1_plus_180")
    errors = pattern_error_set("cam_eccentricity", 4.0, table)
    np.testing.assert_allclose(np.degrees(errors.cam_eccentricity_phase), table, atol=1e-12)
    for type_id in SECTION_6_TYPES:
        if type_id != "cam_eccentricity":
            assert pattern_errors(type_id, 4.0, table) == pattern_errors(type_id, 4.0)


def test_a_scenario_takes_a_reading_or_a_table_and_round_trips():
    named = Scenario.from_dict({**EXAMPLE_SCENARIO, "readings": {"cam_phases": "disc2_is_disc1_plus_180"}})
    assert named.cam_phases_deg == cam_phase_table("disc2_is_disc1_plus_180")
    table = [[10, 20, 30], [190, 200, 210]]
    explicit = Scenario.from_dict({**EXAMPLE_SCENARIO, "readings": {"cam_phases": table}})
    assert explicit.cam_phases_deg == ((10.0, 20.0, 30.0), (190.0, 200.0, 210.0))
    default = Scenario.from_dict(EXAMPLE_SCENARIO)
    for scenario in (named, explicit, default):
        again = Scenario.from_dict(scenario.to_dict())
        assert again == scenario and again.hash() == scenario.hash()
    assert len({named.hash(), explicit.hash(), default.hash()}) == 3
    assert default.cam_phases_deg == cam_phase_table()
    assert default.readings == {"cam_phases": "disc1_cams_1_and_2", "clearance_shape": "circular",
                                "palmgren_reading": "secant"}


def test_the_scenario_readings_reach_the_model_parameters():
    scenario = Scenario.from_dict({**EXAMPLE_SCENARIO,
                                   "readings": {"clearance_shape": "per_axis", "palmgren_reading": "slope"}})
    parameters = scenario.simulation_kwargs()["parameters"]
    assert (parameters.clearance_shape, parameters.palmgren_reading) == ("per_axis", "slope")
    default = Scenario.from_dict(EXAMPLE_SCENARIO).simulation_kwargs()["parameters"]
    assert default == ReducerParameters()


@pytest.mark.parametrize("readings, message", [
    ({"cam_phases": "disc1_is_disc2"}, "scenario.readings.cam_phases: expected one of ['disc1_cams_1_and_2', "
                                       "'disc2_is_disc1_plus_180'] or a 2 x 3 table"),
    ({"cam_phases": [[1, 2, 3]]}, "scenario.readings.cam_phases: expected a reading name or a 2 x 3 table"),
    ({"cam_phases": [[1, 2, 3], [4, 5, "x"]]}, "scenario.readings.cam_phases[1][2]: expected a finite phase (deg)"),
    ({"cam_phases": [[1, 2, 3], [4, 5, math.nan]]}, "scenario.readings.cam_phases[1][2]: expected a finite phase"),
    ({"clearance_shape": "square"}, "scenario.readings.clearance_shape: expected one of ['circular', 'per_axis']"),
    ({"palmgren_reading": "tangent"}, "scenario.readings.palmgren_reading: expected one of ['secant', 'slope']"),
    ({"palmgren": "slope"}, "scenario.readings.palmgren: unknown key"),
])
def test_bad_readings_name_the_field(readings, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        Scenario.from_dict({**EXAMPLE_SCENARIO, "readings": readings})


def test_the_missing_phase_belongs_to_the_default_reading_only():
    data = {**EXAMPLE_SCENARIO, "cam_missing_phase_deg": 45.0, "readings": {"cam_phases": "disc2_is_disc1_plus_180"}}
    with pytest.raises(ValueError, match=re.escape("scenario.cam_missing_phase_deg: fills the phase the reading "
                                                   "'disc1_cams_1_and_2' leaves missing")):
        Scenario.from_dict(data)


# -- the per-axis dead zone ----------------------------------------------------------------
def _bearing_force(parameters, clearance, displacement):
    """Force of the carrier-housing bearing with the carrier moved by ``displacement`` (m)."""
    model = build_model(parameters, ErrorSet(carrier_clearance=clearance))
    q = np.zeros(N_DOF)
    q[17:19] = displacement
    return model.element_forces(q, 0.0)[ELEMENT_GROUPS["carrier_bearing"].start], model


@pytest.mark.parametrize("axis", [(1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)])
def test_the_per_axis_dead_zone_is_the_circular_one_along_an_axis(axis):
    clearance = 5 * UM
    for travel in (0.99 * clearance, clearance + 1 * UM, clearance + 7 * UM):
        circular, _ = _bearing_force(None, clearance, travel * np.array(axis))
        square, _ = _bearing_force(PER_AXIS, clearance, travel * np.array(axis))
        assert square == circular
    assert circular > 0


def test_the_per_axis_dead_zone_is_a_square_of_half_width_the_clearance():
    clearance = 5 * UM
    diagonal = np.array([1.0, 1.0]) / math.sqrt(2)
    # 1.2 delta along the diagonal: past the circle, inside the square (each axis 0.85 delta)
    circular, model = _bearing_force(None, clearance, 1.2 * clearance * diagonal)
    square, _ = _bearing_force(PER_AXIS, clearance, 1.2 * clearance * diagonal)
    assert circular > 0 and square == 0.0
    # each axis 1 um past its band: the load sees (1, 1) um, |e| = sqrt(2) um
    square, model = _bearing_force(PER_AXIS, clearance, (clearance + 1 * UM) * np.array([1.0, 1.0]))
    constant = model.table.constant[ELEMENT_GROUPS["carrier_bearing"].start]
    assert square == pytest.approx((constant * math.sqrt(2) * UM) ** (10 / 9), rel=1e-12)
    # one axis past its band, the other inside: only the first axis' excess loads it
    square, _ = _bearing_force(PER_AXIS, clearance, np.array([clearance + 2 * UM, 0.9 * clearance]))
    assert square == pytest.approx((constant * 2 * UM) ** (10 / 9), rel=1e-12)


def test_the_per_axis_option_marks_every_clearance_bearing_and_only_them():
    table = build_model(PER_AXIS).table
    for group in ("crank_bearing", "cam_bearing", "carrier_bearing"):
        assert set(table.law[ELEMENT_GROUPS[group]]) == {PALMGREN_PER_AXIS}
    assert set(table.law[ELEMENT_GROUPS["pin_contact"]]) == {PALMGREN}
    assert np.array_equal(table.constant, build_model().table.constant)


@pytest.mark.parametrize("damping", [False, True])
def test_the_per_axis_tangent_is_the_derivative_of_the_force(damping):
    errors = ErrorSet.from_dict({"cam_bore_clearance": {"clearance_um": [[1.0, 2.0, 0.5], [1.5, 0.0, 2.5]]},
                                 "crank_hole_clearance": {"clearance_um": 1.0}, "carrier_clearance": {"clearance_um": 2.0},
                                 "carrier_hole": {"magnitude_um": 2.0, "phase_deg": [60, 300, 180]}})
    model = build_model(PER_AXIS, errors)
    theta = 0.37
    q = assert_tangent_is_the_derivative(model, theta, damping, seed=5)
    loaded = [e for group in ("crank_bearing", "cam_bearing") for e in range(*ELEMENT_GROUPS[group].indices(94))
              if model.element_forces(q, theta)[e] > 0]
    assert len(loaded) >= 3  # the check saw the per-axis law under load


def test_without_clearances_the_per_axis_option_changes_nothing():
    errors = ErrorSet.from_dict({"cam_eccentricity": {"magnitude_um": 3.0, "phase_deg": [[90, 270, 0], [270, 180, 90]]}})
    circular = solve_quasistatic(build_model(None, errors), steps_per_crank_rev=8)
    square = solve_quasistatic(build_model(PER_AXIS, errors), steps_per_crank_rev=8)
    assert np.array_equal(square.q, circular.q)


def test_the_per_axis_dead_zone_ripples_four_times_per_turn_of_the_load():
    """The square's free travel is delta along its axes and sqrt(2) delta along its
    diagonals, and a cam bearing's load turns with its cam, 39 times per output
    revolution in the fixed frame: with the per-axis dead zone TE ripples at order
    4 x 39 = 156 (with the circular one it hardly does), and the wind-up grows."""
    errors = ErrorSet.from_dict({"cam_bore_clearance": {"clearance_um": 5.0}})
    circular = solve_quasistatic(build_model(None, errors), steps_per_crank_rev=16).te
    square = solve_quasistatic(build_model(PER_AXIS, errors), steps_per_crank_rev=16).te

    def amplitude(te):
        return np.abs(np.fft.rfft(te - te.mean())) * 2 / te.size

    assert np.argmax(amplitude(square)) == 156
    assert amplitude(square)[156] > 20 * amplitude(circular)[156]
    assert abs(square.mean()) > abs(circular.mean())


def test_the_lockstep_solver_runs_the_per_axis_law_as_the_one_set_solver():
    from rvmodel.solvers import solve_dynamic, solve_dynamic_batch
    fast = dict(steps_per_crank_rev=16, run_in_revolutions=0.02, resolution_tolerance_arcsec=None, max_refinements=0)
    errors = [ErrorSet.from_dict({"cam_bore_clearance": {"clearance_um": c}, "carrier_clearance": {"clearance_um": c}})
              for c in (1.0, 3.0)]
    models = [build_model(PER_AXIS, e) for e in errors] + [build_model(None, errors[0])]
    batch = solve_dynamic_batch(models, **fast)
    for model, result in zip(models, batch):
        assert np.array_equal(result.q, solve_dynamic(model, **fast).q)
    assert not np.array_equal(batch[0].q, batch[2].q)  # the circular set was not run as a per-axis one


# -- the Palmgren reading --------------------------------------------------------------------
def test_the_slope_reading_is_the_secant_law_with_0_9_c_on_the_palmgren_elements_only():
    secant, slope = build_model().table, build_model(SLOPE).table
    palmgren = secant.law != 0
    np.testing.assert_allclose(slope.constant[palmgren], 0.9 * secant.constant[palmgren], rtol=1e-15)
    assert np.array_equal(slope.constant[~palmgren], secant.constant[~palmgren])
    # at a load P the slope of the law is C P^0.1 (N/mm) under the slope reading
    C = ContactStiffness().pin_contact_palmgren * 1e3  # N^0.9 / m
    load = 1000.0
    deflection = load ** 0.9 / (0.9 * C)
    e = ELEMENT_GROUPS["pin_contact"].start
    model = build_model(SLOPE)
    A, _ = model.geometry_at(0.0)
    q = np.zeros(N_DOF)
    q[11:13] = A[e, 0, :2] * deflection
    assert model.element_forces(q, 0.0)[e] == pytest.approx(load, rel=1e-12)
    h = 1e-4 * deflection
    q[11:13] = A[e, 0, :2] * (deflection + h)
    up = model.element_forces(q, 0.0)[e]
    q[11:13] = A[e, 0, :2] * (deflection - h)
    down = model.element_forces(q, 0.0)[e]
    assert (up - down) / (2 * h) == pytest.approx(C * load ** 0.1, rel=1e-6)


def test_the_slope_reading_softens_the_wind_up_but_not_past_the_contacts_share():
    """Every Palmgren deflection grows by 1/0.9 at the same load; the linear sun support
    and meshes do not, so the wind-up grows by a little less than 1/0.9."""
    secant = solve_quasistatic(build_model(), steps_per_crank_rev=8).te.mean()
    slope = solve_quasistatic(build_model(SLOPE), steps_per_crank_rev=8).te.mean()
    assert 1.0 < slope / secant < 1 / 0.9 * (1 + 1e-12)


def test_parameters_from_config_take_the_readings():
    parameters = ReducerParameters.from_dict({"clearance_shape": "per_axis", "palmgren_reading": "slope"})
    assert (parameters.clearance_shape, parameters.palmgren_reading) == ("per_axis", "slope")
    with pytest.raises(ValueError, match=re.escape("parameters.clearance_shape: expected one of")):
        ReducerParameters.from_dict({"clearance_shape": 1})


# -- the reproduction table --------------------------------------------------------------------
def test_the_reproduction_table_runs_every_reading_and_finds_the_closest():
    from rvmodel.study.readings import (READINGS_COLUMNS, closest_readings, reading_combinations,
                                           reproduction_markdown, reproduction_table)
    cam = EXAMPLE_SCENARIO["error_types"]["cam_eccentricity"]
    clearance = EXAMPLE_SCENARIO["error_types"]["cam_bore_clearance"]
    scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "solver": {"steps_per_crank_rev": 8},
                                   "error_types": {"cam_eccentricity": cam, "cam_bore_clearance": clearance}})
    combos = reading_combinations()
    assert len(combos) == 8 and combos[0] == scenario.readings
    table = reproduction_table(scenario, magnitude_um=4.0, stated={"cam_eccentricity": 2.0})
    assert list(table.columns) == READINGS_COLUMNS and len(table) == 2 * 8
    assert table["default_reading"].sum() == 2
    cam_rows = table[table["error_type"] == "cam_eccentricity"]
    # the default reading's row is the scenario's own local study
    from rvmodel.study.local import local_sensitivity
    own = local_sensitivity(scenario.replaced(local={"magnitudes_um": [4.0], "nominal": False}))
    default = cam_rows[cam_rows["default_reading"]].iloc[0]
    assert default["s_te_max_abs_arcsec_per_um"] == own.iloc[0]["s_te_max_abs_arcsec_per_um"]
    # the dead zone's shape moves the clearance, not the cam error (no clearance in its pattern)
    for (cams, palmgren), group in cam_rows.groupby(["cam_phases", "palmgren_reading"]):
        assert group["s_te_p2p_arcsec_per_um"].nunique() == 1
    clearance_rows = table[(table["error_type"] == "cam_bore_clearance") & (table["palmgren_reading"] == "secant")
                           & (table["cam_phases"] == "disc1_cams_1_and_2")]
    assert clearance_rows["s_te_max_abs_arcsec_per_um"].nunique() == 2
    # the cam reading moves the cam sensitivity
    assert cam_rows.groupby("cam_phases")["s_te_max_abs_arcsec_per_um"].first().nunique() == 2
    closest = closest_readings(table)
    assert closest["error_type"].tolist() == ["cam_eccentricity"]
    values = cam_rows[["s_te_max_abs_arcsec_per_um", "s_te_max_abs_urad_per_um", "s_te_p2p_arcsec_per_um",
                       "s_te_p2p_urad_per_um"]].abs().to_numpy()
    assert closest.iloc[0]["relative_difference"] == pytest.approx(np.abs(values - 2.0).min() / 2.0)
    assert table[table["error_type"] == "cam_bore_clearance"]["source_stated_per_um"].isna().all()
    page = reproduction_markdown(table, closest)
    assert page.count("\n| cam_") == 2 and "closest" in page
