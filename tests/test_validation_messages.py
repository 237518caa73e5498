"""Every validation message of the parameters, the geometry and the simulation entry
points, reached and read in full: the exception type, and the whole message
(escaped, anchored at both ends)."""

import math
import re
from dataclasses import fields

import pytest

from rvmodel.reducer.geometry import RVGeometry, inverse_involute
from rvmodel.reducer.parameters import BodyInertia, ContactStiffness, OperatingPoint, ReducerParameters
from rvmodel.simulation import SimulationConfig, load_simulation_config, run_metrics_batch, simulate


def exactly(message):
    return "^" + re.escape(message) + "$"


# -- parameters.py ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", [f.name for f in fields(ContactStiffness)])
def test_stiffness_must_be_positive(name):
    with pytest.raises(ValueError, match=exactly(f"stiffness.{name}: expected a positive number, got 0.0")):
        ContactStiffness(**{name: 0.0})


@pytest.mark.parametrize("name", [f.name for f in fields(BodyInertia)])
def test_inertia_must_be_positive(name):
    values = {f.name: 1.0 for f in fields(BodyInertia)}
    values[name] = -1.0
    with pytest.raises(ValueError, match=exactly(f"inertia.{name}: expected a positive number, got -1.0")):
        BodyInertia(**values)


def test_damping_ratio_must_not_be_negative():
    with pytest.raises(ValueError, match=exactly("parameters.damping_ratio: expected >= 0, got -0.01")):
        ReducerParameters(damping_ratio=-0.01)
    with pytest.raises(ValueError, match=exactly("parameters.damping_ratio: expected >= 0, got nan")):
        ReducerParameters(damping_ratio=math.nan)


def test_source_readings_are_named():
    from rvmodel.reducer.elements import CLEARANCE_SHAPES
    from rvmodel.reducer.parameters import PALMGREN_READINGS
    with pytest.raises(ValueError, match=exactly(f"parameters.clearance_shape: expected one of "
                                                 f"{list(CLEARANCE_SHAPES)}, got 'square'")):
        ReducerParameters(clearance_shape="square")
    message = exactly(f"parameters.palmgren_reading: expected one of {list(PALMGREN_READINGS)}, got 'tangent'")
    with pytest.raises(ValueError, match=message):
        ReducerParameters(palmgren_reading="tangent")
    with pytest.raises(ValueError, match=message):
        ContactStiffness().si("tangent")


@pytest.mark.parametrize("name", ["damping_ramp_depth", "regularisation_translation", "regularisation_rotation"])
def test_small_parameters_must_be_positive(name):
    with pytest.raises(ValueError, match=exactly(f"parameters.{name}: expected a positive number, got 0")):
        ReducerParameters(**{name: 0})


def test_parameters_from_dict_names_unknown_fields():
    known = sorted(f.name for f in fields(ReducerParameters))
    with pytest.raises(ValueError, match=exactly(f"parameters.dampnig_ratio: unknown key; expected one of {known}")):
        ReducerParameters.from_dict({"dampnig_ratio": 0.05})
    stiffness = sorted(f.name for f in fields(ContactStiffness))
    with pytest.raises(ValueError, match=exactly(f"parameters.stiffness.pin_palmgren: unknown key; expected one of "
                                                 f"{stiffness}")):
        ReducerParameters.from_dict({"stiffness": {"pin_palmgren": 1.0}})
    inertia = sorted(f.name for f in fields(BodyInertia))
    with pytest.raises(ValueError, match=exactly(f"parameters.inertia.sun_inertia: unknown key; expected one of "
                                                 f"{inertia}")):
        ReducerParameters.from_dict({"inertia": {"sun_inertia": 1.0}})
    with pytest.raises(ValueError, match=exactly("parameters.inertia: expected a mapping of masses and inertias or "
                                                 "'spec_reference', got 'spec'")):
        ReducerParameters.from_dict({"inertia": "spec"})
    # a bad value inside a section gets that section's message
    with pytest.raises(ValueError, match=exactly("parameters.stiffness.cam_bearing_palmgren: expected > 0, got -1")):
        ReducerParameters.from_dict({"stiffness": {"cam_bearing_palmgren": -1}})


@pytest.mark.parametrize("name, value, message", [
    ("load_torque", float("nan"), "operating.load_torque: expected a finite torque (N m, either sign), got nan"),
    ("output_speed_rpm", 0.0, "operating.output_speed_rpm: expected a finite non-zero speed (rpm, either sign), "
                              "got 0.0"),
    ("load_inertia", -0.5, "operating.load_inertia: expected >= 0 kg m^2, got -0.5"),
])
def test_operating_point_bounds(name, value, message):
    with pytest.raises(ValueError, match=exactly(message)):
        OperatingPoint(**{name: value})


def test_operating_point_from_dict_names_unknown_fields():
    with pytest.raises(ValueError, match=exactly("operating.load_torque_nm: unknown key; expected one of "
                                                 "['load_inertia_kg_m2', 'load_torque_n_m', 'output_speed_rpm']")):
        OperatingPoint.from_dict({"load_torque_nm": 784})
    with pytest.raises(ValueError, match=exactly("operating.load_torque_n_m: expected >= -3920 N m (the RV-80E's "
                                                 "momentary maximum, 5 x the rated 784 N m), got -5000")):
        OperatingPoint.from_dict({"load_torque_n_m": -5000})  # named as the config writes it
    with pytest.raises(ValueError, match=exactly("operating.output_speed_rpm: expected a non-zero speed (rpm, either "
                                                 "sign), got 0")):
        OperatingPoint.from_dict({"output_speed_rpm": 0})
    assert OperatingPoint.from_dict({"load_torque_n_m": -784, "output_speed_rpm": -15}).load_torque == -784.0


# -- geometry.py -----------------------------------------------------------------------------
def test_inverse_involute_refuses_non_positive_values():
    with pytest.raises(ValueError, match=exactly("inverse_involute: expected a positive value, got 0.0")):
        inverse_involute(0.0)


@pytest.mark.parametrize("name", ["module", "sun_face_width", "disc_face_width", "pin_circle_radius", "pin_radius",
                                  "pin_face_width", "eccentricity", "pressure_angle"])
def test_geometry_lengths_and_angle_must_be_positive(name):
    with pytest.raises(ValueError, match=exactly(f"geometry.{name}: expected a positive value, got -0.001")):
        RVGeometry(**{name: -0.001})


def test_geometry_consistency_messages():
    with pytest.raises(ValueError, match=exactly("geometry.disc_teeth: a cycloid disc has one tooth fewer than the "
                                                 "pin gear has pins (expected 39, got 40)")):
        RVGeometry(disc_teeth=40)
    with pytest.raises(ValueError, match=exactly("geometry.planet_angles: expected three crank positions")):
        RVGeometry(planet_angles=(0.0, math.pi))
    with pytest.raises(ValueError, match=exactly("geometry.disc_phases: expected two disc phases")):
        RVGeometry(disc_phases=(0.0,))
    with pytest.raises(ValueError, match=exactly("geometry.eccentricity: the pitch point R_e z_b must lie inside "
                                                 "the pin circle")):
        RVGeometry(eccentricity=2e-3)  # 40 x 2 mm = 80 mm > 76.5 mm


def test_geometry_from_engineering_names_unknown_fields():
    known = sorted(RVGeometry.__dataclass_fields__)
    with pytest.raises(ValueError, match=exactly(f"geometry: unknown field(s) ['eccentricty']; "
                                                 f"expected some of {known}")):
        RVGeometry.from_engineering(eccentricty_mm=1.5)
    with pytest.raises(ValueError, match=exactly("geometry.pin_radius: expected a positive value, got -0.003")):
        RVGeometry.from_engineering(pin_radius_mm=-3)  # converted, then checked under the field's SI name


# -- simulation.py ---------------------------------------------------------------------------
def test_simulate_and_batch_name_the_solver():
    message = exactly("solver: expected one of ['dynamic', 'quasistatic'], got 'static'")
    with pytest.raises(ValueError, match=message):
        simulate(solver="static")
    with pytest.raises(ValueError, match=message):
        run_metrics_batch([None], solver="static")


def test_simulation_config_messages():
    with pytest.raises(ValueError, match=exactly("config.solvers: unknown key; expected one of "
                                                 "['errors', 'operating', 'parameters', 'solver', 'torsion']")):
        SimulationConfig.from_dict({"solvers": {}})
    with pytest.raises(ValueError, match=exactly("config.solver.name: expected one of ['dynamic', 'quasistatic'], "
                                                 "got 'newmark'")):
        SimulationConfig.from_dict({"solver": {"name": "newmark"}})
    with pytest.raises(ValueError, match=exactly("config.solver.numerical_damping: not an option of the quasistatic "
                                                 "solver; expected one of ['ftol', "
                                                 "'load_ramp_steps', 'max_iter', 'steps_per_crank_rev', 'xtol']")):
        SimulationConfig.from_dict({"solver": {"numerical_damping": 0.05}})


def test_load_simulation_config_messages(tmp_path):
    missing = tmp_path / "none.yaml"
    with pytest.raises(ValueError, match=exactly(f"config: no such file {str(missing)!r}")):
        load_simulation_config(missing)
    listed = tmp_path / "list.yaml"
    listed.write_text("- solver\n- errors\n")
    with pytest.raises(ValueError, match=exactly(f"config: {listed} must hold a mapping at the top level, got list")):
        load_simulation_config(listed)
    assert load_simulation_config(None).solver == "quasistatic"
