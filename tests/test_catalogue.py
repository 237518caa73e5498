"""The error catalogue maps one magnitude to the spec's patterns (docs/model.md, "The sensitivity study")."""

import doctest

import numpy as np
import pytest

from rvmodel.study import catalogue
from rvmodel.study.catalogue import (cam_phase_table, ERROR_TYPES, SECTION_6_TYPES, pattern_error_set, unit_error_set,
                                        unit_inputs)
from rvmodel.reducer.errors import ERROR_FIELDS

SPEC_IDS = ["pin_radial", "pin_pitch", "pin_radius", "disc_profile_radial", "disc_pitch", "disc_bore",
            "cam_eccentricity", "carrier_hole", "carrier_assembly", "carrier_clearance", "cam_bore_clearance",
            "crank_hole_clearance", "sun_eccentricity", "sun_assembly", "planet_eccentricity",
            "sun_planet_backlash"]
UM = 1e-6
E = 3.7


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(catalogue)
    assert attempted > 0 and failures == 0


def test_catalogue_holds_the_section_8_ids_with_labels():
    assert list(ERROR_TYPES) == SPEC_IDS
    assert set(SECTION_6_TYPES) == set(SPEC_IDS[:11]) - {"pin_radius"}
    for type_id, error_type in ERROR_TYPES.items():
        assert error_type.id == type_id and error_type.unit == "um"
        assert error_type.label and error_type.label != type_id and error_type.description


def _changed_fields(errors):
    return {name for name in ERROR_FIELDS
            for attr in ([name] if ERROR_FIELDS[name][0] != "profile" else [name + "_cos", name + "_sin"])
            if np.any(np.asarray(getattr(errors, attr)) != 0)}


@pytest.mark.parametrize("type_id", SPEC_IDS)
def test_pattern_touches_only_its_own_error(type_id):
    assert _changed_fields(pattern_error_set(type_id, E)) == {type_id}
    assert pattern_error_set(type_id, 0.0).is_zero()


@pytest.mark.parametrize("type_id", ["pin_radial", "pin_pitch", "pin_radius"])
def test_pin_patterns_are_e_sin_2phi(type_id):
    phi = 2 * np.pi * np.arange(40) / 40  # phi_k = 2 pi (k - 1) / 40
    np.testing.assert_allclose(getattr(pattern_error_set(type_id, E), type_id), E * UM * np.sin(2 * phi), atol=1e-18)


@pytest.mark.parametrize("type_id", ["disc_profile_radial", "disc_pitch"])
def test_disc_profile_patterns_are_e_sin_2theta_on_both_discs(type_id):
    errors = pattern_error_set(type_id, E)
    expected_sin = np.zeros((2, 20))
    expected_sin[:, 2] = E * UM
    np.testing.assert_allclose(getattr(errors, type_id + "_sin"), expected_sin, atol=1e-18)
    np.testing.assert_allclose(getattr(errors, type_id + "_cos"), 0.0, atol=1e-18)


@pytest.mark.parametrize("type_id, phases", [
    ("disc_bore", [[60, 210, 180], [60, 210, 180]]),
    ("cam_eccentricity", [[90, 270, 0], [270, 180, 90]]),
    ("carrier_hole", [60, 300, 180]),
    ("planet_eccentricity", [0, 0, 0]),
    ("carrier_assembly", 0), ("sun_eccentricity", 0), ("sun_assembly", 0),
])
def test_polar_patterns_have_the_spec_phases(type_id, phases):
    errors = pattern_error_set(type_id, E)
    np.testing.assert_allclose(getattr(errors, type_id), np.full(np.shape(phases), E * UM))
    np.testing.assert_allclose(np.degrees(getattr(errors, type_id + "_phase")), phases, atol=1e-12)


def test_missing_cam_phase_is_configurable_and_touches_only_that_cam():
    default = pattern_error_set("cam_eccentricity", E)
    other = pattern_error_set("cam_eccentricity", E, cam_phase_table(missing_phase_deg=135.0))
    diff = ~np.isclose(default.cam_eccentricity_phase, other.cam_eccentricity_phase)
    assert diff.tolist() == [[False, False, True], [False, False, False]]
    assert np.isclose(np.degrees(other.cam_eccentricity_phase[0, 2]), 135.0)


@pytest.mark.parametrize("type_id, factors", [
    ("cam_bore_clearance", [[1, 1, 0], [1, 0, 1]]),
    ("crank_hole_clearance", [1, 1, 1]),
    ("sun_planet_backlash", [1, 1, 1]),
    ("carrier_clearance", 1),
])
def test_clearance_patterns(type_id, factors):
    np.testing.assert_allclose(getattr(pattern_error_set(type_id, E), type_id), E * UM * np.asarray(factors))


def test_negative_polar_magnitude_is_the_opposite_phase_and_negative_clearance_fails():
    errors = pattern_error_set("carrier_hole", -E)
    np.testing.assert_allclose(errors.carrier_hole, E * UM)
    np.testing.assert_allclose(np.degrees(errors.carrier_hole_phase), [240, 120, 0], atol=1e-12)
    with pytest.raises(ValueError, match="magnitude_um"):
        pattern_error_set("carrier_clearance", -1.0)
    with pytest.raises(ValueError, match="type_id"):
        pattern_error_set("gear_wobble", 1.0)


@pytest.mark.parametrize("type_id", SPEC_IDS)
def test_unit_input_names_end_with_their_unit_and_are_unique(type_id):
    names = unit_inputs(type_id)
    assert len(set(names)) == len(names)
    assert all(n.startswith(type_id + "_") and (n.endswith("_um") or n.endswith("_phase_deg")) for n in names)
    kind, shape = ERROR_FIELDS[type_id]
    count = {"profile": 2 * 39}.get(kind, int(np.prod(shape)) if shape else 1)
    assert len(names) == (2 * count if kind == "polar" else count)


def test_unit_error_set_places_each_value_on_its_element():
    names = unit_inputs("cam_eccentricity")
    values = dict(zip(names, list(range(1, 7)) + [10.0 * k for k in range(6)]))
    errors = unit_error_set("cam_eccentricity", values)
    np.testing.assert_allclose(errors.cam_eccentricity * 1e6, [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_allclose(np.degrees(errors.cam_eccentricity_phase), [[0, 10, 20], [30, 40, 50]], atol=1e-12)
    assert values["cam_eccentricity_disc2_crank1_um"] == 4

    pins = dict(zip(unit_inputs("pin_pitch"), np.linspace(-2, 2, 40)))
    np.testing.assert_allclose(unit_error_set("pin_pitch", pins).pin_pitch * 1e6, np.linspace(-2, 2, 40))


def test_unit_profile_values_go_through_the_tooth_form():
    rng = np.random.default_rng(0)
    teeth = rng.normal(size=(2, 39))
    errors = unit_error_set("disc_profile_radial", dict(zip(unit_inputs("disc_profile_radial"), teeth.ravel())))
    orders = np.arange(20)
    for j, psi in enumerate([0.0, np.pi]):  # tooth m of disc j at theta = psi_j + 2 pi (m - 1) / 39
        theta = psi + 2 * np.pi * np.arange(39) / 39
        value = (errors.disc_profile_radial_cos[j] * np.cos(np.outer(theta, orders))
                 + errors.disc_profile_radial_sin[j] * np.sin(np.outer(theta, orders))).sum(axis=1)
        np.testing.assert_allclose(value * 1e6, teeth[j], atol=1e-9)


def test_unit_error_set_rejects_missing_inputs_and_negative_clearances():
    with pytest.raises(ValueError, match="missing"):
        unit_error_set("carrier_hole", {"carrier_hole_crank1_um": 1.0})
    names = unit_inputs("crank_hole_clearance")
    with pytest.raises(ValueError, match="crank_hole_clearance_crank2_um"):
        unit_error_set("crank_hole_clearance", dict(zip(names, [1.0, -1.0, 1.0])))
