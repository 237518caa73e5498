"""Element laws, the Newton tangent, error-set validation and metrics."""

import math
from pathlib import Path

import numpy as np
import pytest

from rvmodel import ErrorSet, build_model, solve_quasistatic, ConvergenceError, te_metrics
from rvmodel.reducer.elements import N_DOF, N_ELEMENTS, ELEMENT_GROUPS, PIN0
from rvmodel.metrics import harmonic_amplitudes, leading_orders, ARCSEC_PER_RAD
from rvmodel.reducer.parameters import ContactStiffness

from _tangent import assert_tangent_is_the_derivative


def test_palmgren_law_matches_the_source_table_at_a_known_load():
    """k = C P^0.1 (N/mm, N) read as a secant law: P = (C delta)^(10/9)."""
    C = ContactStiffness().pin_contact_palmgren
    load = 1000.0  # N
    deflection_mm = load**0.9 / C
    model = build_model()
    e = ELEMENT_GROUPS["pin_contact"].start
    # a pure penetration of the first pin of disc 1: move the disc along the contact normal
    A, b = model.geometry_at(0.0)
    normal = A[e, 0, :2]
    q = np.zeros(N_DOF)
    q[11:13] = normal * deflection_mm * 1e-3
    force = model.element_forces(q, 0.0)[e]
    assert force == pytest.approx(load, rel=1e-12)
    assert force / deflection_mm == pytest.approx(C * load**0.1, rel=1e-12)  # secant, N/mm


def test_bearing_has_a_circular_dead_zone():
    clearance = 5e-6
    model = build_model(errors=ErrorSet(carrier_clearance=clearance))
    e = ELEMENT_GROUPS["carrier_bearing"].start
    for direction in np.linspace(0, 2 * np.pi, 7):
        q = np.zeros(N_DOF)
        u = np.array([math.cos(direction), math.sin(direction)])
        q[17:19] = 0.999 * clearance * u
        assert model.element_forces(q, 0.0)[e] == 0.0
        q[17:19] = (clearance + 1e-6) * u
        expected = (model.table.constant[e] * 1e-6) ** (10 / 9)
        assert model.element_forces(q, 0.0)[e] == pytest.approx(expected, rel=1e-9)


def test_compression_only_contacts_carry_no_tension():
    model = build_model()
    e = ELEMENT_GROUPS["pin_contact"].start
    A, _ = model.geometry_at(0.0)
    q = np.zeros(N_DOF)
    q[11:13] = -A[e, 0, :2] * 1e-6
    assert model.element_forces(q, 0.0)[e] == 0.0


@pytest.mark.parametrize("damping", [False, True])
@pytest.mark.parametrize("load", [784.0, -784.0], ids=["drive-flank", "back-flank"])
def test_tangent_is_the_derivative_of_the_force(damping, load):
    """Newton's quadratic convergence (and the tight tolerances the finite-difference
    sensitivities need) rest on an exact tangent, damping terms included; at a negative
    load the back flanks carry it."""
    from rvmodel import OperatingPoint
    errors = ErrorSet.from_dict({"cam_bore_clearance": {"clearance_um": 1.0},
                                 "carrier_hole": {"magnitude_um": 2.0, "phase_deg": [60, 300, 180]},
                                 "sun_planet_backlash": {"clearance_um": [0.0, 1.0, 2.0]}})
    model = build_model(errors=errors, operating=OperatingPoint(load_torque=load))
    theta = 0.21
    q = assert_tangent_is_the_derivative(model, theta, damping)
    flank = ELEMENT_GROUPS["sun_planet_mesh" if load > 0 else "sun_planet_back_flank"]
    assert np.all(model.element_forces(q, theta)[flank] > 0)  # the loaded flank is the one tested


def test_newton_failure_raises_instead_of_returning_nan():
    model = build_model(errors=ErrorSet.from_dict({"cam_eccentricity": {"magnitude_um": 5}}))
    with pytest.raises(ConvergenceError, match="Newton failed"):
        solve_quasistatic(model, steps_per_crank_rev=8, max_iter=1)


# -- error set ---------------------------------------------------------------------------------
def test_error_set_rejects_unknown_names_wrong_shapes_and_negative_clearances():
    with pytest.raises(ValueError, match=r"errors\.cam_eccentricty: unknown key"):
        ErrorSet.from_dict({"cam_eccentricty": {"magnitude_um": 1}})
    with pytest.raises(ValueError, match=r"pin_radial.deviation_um: expected a number or shape \(40,\)"):
        ErrorSet.from_dict({"pin_radial": {"deviation_um": [1, 2, 3]}})
    with pytest.raises(ValueError, match=r"cam_bore_clearance.clearance_um: expected >= 0"):
        ErrorSet.from_dict({"cam_bore_clearance": {"clearance_um": -1}})
    with pytest.raises(ValueError, match="sun_planet_backlash"):
        ErrorSet.from_dict({"sun_planet_backlash": {"clearance_um": [0, -0.5, 1]}})
    with pytest.raises(ValueError, match=r"carrier_clearance.magnitude_um: unknown key"):
        ErrorSet.from_dict({"carrier_clearance": {"magnitude_um": 1}})
    with pytest.raises(ValueError, match=r"order: expected <= 19"):
        ErrorSet.from_dict({"disc_pitch": {"harmonics": [{"order": 25, "amplitude_um": 1}]}})


def test_error_set_round_trips_through_its_dict_form():
    errors = ErrorSet.from_dict({
        "cam_eccentricity": {"magnitude_um": [[1, 2, 3], [4, 5, 6]], "phase_deg": [[90, 270, 0], [270, 180, 90]]},
        "disc_profile_radial": {"harmonics": [{"order": 2, "amplitude_um": 3, "phase_deg": 40, "disc": 2}]},
        "pin_pitch": {"deviation_um": np.linspace(-1, 1, 40).tolist()},
    })
    again = ErrorSet.from_dict(errors.to_dict())
    for name in ("cam_eccentricity", "cam_eccentricity_phase", "disc_profile_radial_cos", "disc_profile_radial_sin",
                 "pin_pitch"):
        assert np.allclose(getattr(again, name), getattr(errors, name), rtol=1e-12, atol=1e-18)


def test_tooth_values_become_a_profile_through_them():
    """Per-tooth deviations: the trigonometric interpolant passes through each tooth's value."""
    rng = np.random.default_rng(3)
    values = rng.uniform(-2, 2, size=(2, 39))
    errors = ErrorSet.from_dict({"disc_profile_radial": {"tooth_um": values.tolist()}})
    theta = 2 * np.pi * np.arange(39) / 39
    orders = np.arange(20)
    for j, psi in enumerate((0.0, np.pi)):
        angle = psi + theta
        profile = (errors.disc_profile_radial_cos[j] @ np.cos(np.outer(orders, angle))
                   + errors.disc_profile_radial_sin[j] @ np.sin(np.outer(orders, angle)))
        assert np.allclose(profile * 1e6, values[j], atol=1e-9)


# -- metrics -----------------------------------------------------------------------------------
def test_metrics_of_a_known_signal():
    theta = 2 * np.pi * np.arange(1024) / 1024
    te = -50e-6 + 2e-6 * np.sin(40 * theta) + 1e-6 * np.cos(3 * theta + 0.4)
    m = te_metrics(te)
    assert m["te_mean_urad"] == pytest.approx(-50.0, abs=1e-9)
    assert m["te_order_40_arcsec"] == pytest.approx(2e-6 * ARCSEC_PER_RAD, rel=1e-9)
    assert m["te_order_3_arcsec"] == pytest.approx(1e-6 * ARCSEC_PER_RAD, rel=1e-9)
    assert m["te_order_40_urad"] == pytest.approx(2.0, rel=1e-9)
    assert m["te_max_abs_urad"] == pytest.approx(np.max(np.abs(te)) * 1e6)
    assert m["te_p2p_arcsec"] == pytest.approx(np.ptp(te) * ARCSEC_PER_RAD)
    assert m["te_rms_urad"] == pytest.approx(np.sqrt(np.mean(te**2)) * 1e6)
    assert [order for order, _ in leading_orders(te, 2)] == [40, 3]
    assert math.isnan(harmonic_amplitudes(te, [600])[600])  # beyond Nyquist: not resolved


def test_internal_force_is_the_gradient_of_the_elastic_energy():
    """The quasi-static line search descends this energy; it must be the potential of F."""
    errors = ErrorSet.from_dict({"cam_bore_clearance": {"clearance_um": 1.0}, "carrier_clearance": {"clearance_um": 2},
                                 "cam_eccentricity": {"magnitude_um": 3.0, "phase_deg": 90}})
    model = build_model(errors=errors)
    from rvmodel.solvers import static_equilibrium
    q, _ = static_equilibrium(model, 0.4)
    A, b = model.geometry_at(0.4)
    zeros = np.zeros(N_DOF)

    def energy_and_force(qq):
        F = np.empty(N_DOF)
        K = np.empty((N_DOF, N_DOF))
        energy = model.internal(qq, zeros, 0.0, A, b, A * 0, b * 0, np.zeros(N_ELEMENTS), False, F, K)
        return energy, F

    _, F0 = energy_and_force(q)
    for k in range(N_DOF):
        h = 1e-10 if model.length_scale[k] == 1.0 else 2e-9
        dq = np.zeros(N_DOF)
        dq[k] = h
        numeric = (energy_and_force(q + dq)[0] - energy_and_force(q - dq)[0]) / (2 * h)
        assert numeric == pytest.approx(F0[k], rel=1e-5, abs=1e-6 * np.abs(F0).max()), k


@pytest.mark.parametrize("magnitudes_um", [
    # Monte Carlo draws of the source study on which a residual-norm line search stalled
    (4.50, 8.46, 4.95, 4.09, 9.68, 2.71, 11.21, 3.09, 14.47, 3.95),
    (12.32, 9.40, 4.89, 7.23, 4.18, 5.40, 0.48, 1.10, 11.39, 7.20),
    (15.0,) * 10,
])
def test_large_combined_errors_converge_at_rated_load(magnitudes_um):
    """All ten error types of the source study together: the first angle is far from
    the bilateral start, and the energy line search must still get there."""
    from rvmodel.study.catalogue import SECTION_6_TYPES, pattern_errors, combine_errors
    errors = combine_errors(*[pattern_errors(t, e) for t, e in zip(SECTION_6_TYPES, magnitudes_um)])
    result = solve_quasistatic(build_model(errors=errors), steps_per_crank_rev=8)
    assert np.all(np.isfinite(result.te))
    assert np.allclose(result.input_torque() * 81, 784.0, rtol=1e-6)


def test_profile_modifications_are_the_clearances_they_imply():
    """Equidistant modification dr is a uniform clearance along every contact normal, the
    same gap as every pin smaller by dr; a radial shift dR of the generating pin circle is
    the same gap as every pin moved inward by dR."""
    from rvmodel import RVGeometry, ReducerParameters
    dr, dR = 4e-6, -3e-6
    modified = ReducerParameters(geometry=RVGeometry(equidistant_modification=dr, radial_shift_modification=dR))
    model = build_model(modified)
    smaller_pins = build_model(errors=ErrorSet(pin_radius=np.full(40, -dr), pin_radial=np.full(40, -dR)))
    for theta in (0.0, 0.77):
        assert np.allclose(model.geometry_at(theta)[1], smaller_pins.geometry_at(theta)[1], rtol=0, atol=1e-18)
    ideal = solve_quasistatic(build_model(), steps_per_crank_rev=8).te
    with_backlash = solve_quasistatic(model, steps_per_crank_rev=8).te
    # the backlash is taken up by the disc before it carries load: more wind-up
    assert np.all(with_backlash < ideal - 1e-6)


def test_disc_profile_error_enters_the_pin_gap_at_the_contacts_body_angle():
    """The gap's profile term, recomputed independently: contact point Q = C_k - r_pin n,
    body angle atan2(Q - O_d) - theta_d, deviation (radial e_r + pitch e_t) projected on n."""
    errors = ErrorSet.from_dict({
        "disc_profile_radial": {"harmonics": [{"order": 2, "amplitude_um": 3},
                                              {"order": 5, "amplitude_um": 1, "phase_deg": 30, "disc": 2}]},
        "disc_pitch": {"harmonics": [{"order": 3, "amplitude_um": 2, "phase_deg": 10}]}})
    model = build_model(errors=errors)
    g = model.parameters.geometry
    orders = np.arange(20)
    for theta in (0.0, 0.3, 2.2, 5.9):
        _, b = model.geometry_at(theta)
        for j in range(2):
            chi = g.eccentric_ratio * theta + g.disc_phases[j]
            e_chi = np.array([np.cos(chi), np.sin(chi)])
            for k in range(40):
                pin = g.pin_circle_radius * np.array([np.cos(g.pin_angles[k]), np.sin(g.pin_angles[k])])
                n = (pin - g.eccentricity * g.pin_count * e_chi)
                n /= np.linalg.norm(n)
                contact = pin - g.pin_radius * n - g.eccentricity * e_chi
                body = np.arctan2(contact[1], contact[0]) - theta
                radial = (errors.disc_profile_radial_cos[j] @ np.cos(orders * body)
                          + errors.disc_profile_radial_sin[j] @ np.sin(orders * body))
                pitch = errors.disc_pitch_cos[j] @ np.cos(orders * body) + errors.disc_pitch_sin[j] @ np.sin(orders * body)
                e_r = np.array([np.cos(body + theta), np.sin(body + theta)])
                e_t = np.array([-e_r[1], e_r[0]])
                assert b[PIN0 + 40 * j + k, 0] == pytest.approx(n @ (radial * e_r + pitch * e_t), abs=1e-18)


def test_geometry_rates_are_the_derivative_of_the_geometry():
    """The dynamic solver's analytic A'(t), b'(t) against central differences of the
    geometry, on a set with every kind of geometric term: eccentricities, bore and hole
    errors, pin and profile errors (``loose_montecarlo_84``, plus sun and planet errors)
    and a modified profile.  The difference falls as h^2 (truncation), so with h = 1e-6
    it is below 1e-7 of each row's scale."""
    import json
    from pathlib import Path
    from rvmodel import RVGeometry, ReducerParameters
    from rvmodel.reducer.elements import element_geometry, element_geometry_and_rates, CARRIER_BEARING, N_PIN_CONTACTS, PIN0
    data = json.loads((Path(__file__).parent / "data" / "rattling_crank_error_sets.json").read_text())
    errors = data["loose_montecarlo_84"] | {"sun_eccentricity": {"magnitude_um": 3.0, "phase_deg": 20.0},
                                             "sun_assembly": {"magnitude_um": 2.0, "phase_deg": 70.0},
                                             "planet_eccentricity": {"magnitude_um": [1.0, 2.0, 3.0],
                                                                     "phase_deg": [10.0, 50.0, 250.0]},
                                             "sun_planet_backlash": {"clearance_um": [1.0, 2.0, 3.0]}}
    parameters = ReducerParameters(geometry=RVGeometry(equidistant_modification=2e-6, radial_shift_modification=-3e-6))
    model = build_model(parameters, ErrorSet.from_dict(errors))
    args = (model.geo, model.planet_directions, model.disc_directions, model.pin_directions, model.err_vectors,
            model.err_pins, model.profile, model.profile_orders)
    assert model.profile_orders.max() > 0 and np.abs(model.err_pins).max() > 0
    rows = np.r_[0:PIN0, CARRIER_BEARING]  # the pin contacts' rows live in pins

    def geometry(theta):
        A, b, pins = np.zeros((N_ELEMENTS, 2, 6)), np.zeros((N_ELEMENTS, 2)), np.zeros((4, N_PIN_CONTACTS))
        element_geometry(theta, *args, A, b, pins)
        return A[rows], b[rows], pins

    omega, h = 1.3, 1e-6
    for theta in (0.3, 1.7, 4.1):
        A, b, pins = np.zeros((N_ELEMENTS, 2, 6)), np.zeros((N_ELEMENTS, 2)), np.zeros((4, N_PIN_CONTACTS))
        Adot, bdot, pin_rates = np.zeros_like(A), np.zeros_like(b), np.zeros_like(pins)
        element_geometry_and_rates(theta, omega, *args, A, b, pins, Adot, bdot, pin_rates)
        value = geometry(theta)
        for computed, expected in zip((A[rows], b[rows], pins), value):
            np.testing.assert_array_equal(computed, expected)  # the same geometry
        plus, minus = geometry(theta + h), geometry(theta - h)
        for computed, p, m in zip((Adot[rows], bdot[rows], *pin_rates), (*plus[:2], *plus[2]), (*minus[:2], *minus[2])):
            expected = (p - m) / (2 * h) * omega
            assert np.max(np.abs(computed - expected)) <= 1e-7 * np.max(np.abs(expected)), computed.shape


def test_element_groups_are_laid_out_as_the_kernels_take_them():
    """internal_force reads the elements by group (elements.py's order): the sun support (a
    linear spring without clearance on the sun's x, y, its gap rows the unit rows), the meshes (linear, scalar,
    compression-only, on five DOFs: the drive flanks, then the back flanks), the Palmgren bearings with a dead zone
    (assembly.BEARINGS), the pins."""
    from rvmodel.numerics.assembly import BEARINGS
    from rvmodel.reducer.elements import (CRANK_BEARING0, ELEMENT_GROUPS, LINEAR, MESH0, PALMGREN, SCALAR, SUN_SUPPORT,
                                  VECTOR)
    table = build_model(None, ErrorSet(carrier_clearance=3e-6)).table
    e = SUN_SUPPORT
    assert (table.kind[e], table.law[e], table.clearance[e], table.n_local[e]) == (VECTOR, LINEAR, 0.0, 2)
    assert list(table.dofs[e, :2]) == [0, 1] and not table.compression_only[e]
    meshes = [e for group in ("sun_planet_mesh", "sun_planet_back_flank")
              for e in range(N_ELEMENTS)[ELEMENT_GROUPS[group]]]
    assert meshes == list(range(MESH0, CRANK_BEARING0)) and SUN_SUPPORT < MESH0
    for e in meshes:
        assert (table.kind[e], table.law[e], table.n_local[e]) == (SCALAR, LINEAR, 5) and table.compression_only[e]
    bearings = [e for group in ("crank_bearing", "cam_bearing", "carrier_bearing")
                for e in range(N_ELEMENTS)[ELEMENT_GROUPS[group]]]
    assert sorted(BEARINGS.tolist()) == bearings
    assert all(table.kind[e] == VECTOR and table.law[e] == PALMGREN for e in bearings)
    covered = {SUN_SUPPORT} | set(meshes) | set(bearings) | set(range(N_ELEMENTS)[ELEMENT_GROUPS["pin_contact"]])
    assert covered == set(range(N_ELEMENTS))
    # the sun support's gap rows are the unit rows on the sun's x, y, which do not turn (the
    # kernels read them as any rows; docs/model.md states the support so)
    from rvmodel.reducer.elements import element_geometry_and_rates
    model = build_model(None, ErrorSet(sun_assembly=2e-6))
    for theta in (0.0, 1.3, 4.0):
        A, Adot = np.empty((N_ELEMENTS, 2, 6)), np.empty((N_ELEMENTS, 2, 6))
        b, bdot = np.empty((N_ELEMENTS, 2)), np.empty((N_ELEMENTS, 2))
        pins, rates = np.empty((4, 80)), np.empty((4, 80))
        element_geometry_and_rates(theta, model.carrier_speed, model.geo, model.planet_directions,
                                   model.disc_directions, model.pin_directions, model.err_vectors, model.err_pins,
                                   model.profile, model.profile_orders, A, b, pins, Adot, bdot, rates)
        assert np.array_equal(A[SUN_SUPPORT], np.eye(2, 6)) and not Adot[SUN_SUPPORT].any()
