"""Consistency checks of every element and law of the model, each a real assertion."""

import math

import numpy as np
import pytest

from rvmodel import (ErrorSet, OperatingPoint, ReducerParameters, RVGeometry, ContactStiffness, build_model,
                     solve_quasistatic, solve_dynamic, te_metrics, ARCSEC_PER_RAD)
from rvmodel.reducer.elements import N_ELEMENTS, rigid_mechanism_motion, ELEMENT_GROUPS
from rvmodel.solvers.dynamic import PREDICTORS

STEPS = 16  # per crank revolution: enough for these checks, fast


def quasistatic_te(errors=None, parameters=None, load=784.0, steps=STEPS, **kw):
    model = build_model(parameters, errors, OperatingPoint(load_torque=load))
    return solve_quasistatic(model, steps_per_crank_rev=steps, **kw)


def asymmetric_errors(scale_um=2.0):
    return ErrorSet.from_dict({
        "cam_eccentricity": {"magnitude_um": [[scale_um, 0.5 * scale_um, 0], [scale_um, scale_um, 0.3 * scale_um]],
                             "phase_deg": [[90, 270, 0], [270, 180, 90]]},
        "cam_bore_clearance": {"clearance_um": [[scale_um, scale_um, 0], [scale_um, 0, scale_um]]},
        "disc_bore": {"magnitude_um": [[scale_um, 0, 0], [0, 0.5 * scale_um, 0]], "phase_deg": 60},
        "disc_profile_radial": {"harmonics": [{"order": 2, "amplitude_um": scale_um, "disc": 1},
                                              {"order": 3, "amplitude_um": 0.5 * scale_um, "phase_deg": 30,
                                               "disc": 2}]},
        "pin_radial": {"deviation_um": (scale_um * np.sin(2 * 2 * np.pi * np.arange(40) / 40)).tolist()},
    })


# -- geometry --------------------------------------------------------------------------------
def test_derived_geometry_matches_the_spec_table():
    g = RVGeometry()
    assert math.degrees(g.operating_pressure_angle) == pytest.approx(19.76, abs=0.005)
    assert g.crank_axis_radius * 1e3 == pytest.approx(41.94, abs=0.005)
    assert g.sun_base_radius * 1e3 == pytest.approx(13.16, abs=0.005)
    assert g.planet_base_radius * 1e3 == pytest.approx(26.31, abs=0.005)
    assert g.ratio == 81
    assert g.crank_ratio == -40 and g.eccentric_ratio == -39


# -- 1. kinematics ---------------------------------------------------------------------------
@pytest.mark.parametrize("theta", [0.0, 0.37, 1.9, 4.4])
def test_theoretical_motion_changes_no_gap(theta):
    """a(t) . v_rigid + (dg/du_s) * ratio = 0 for every element, with or without errors."""
    model = build_model(errors=asymmetric_errors())
    A, _ = model.geometry_at(theta)
    v, sun_rotation = rigid_mechanism_motion(model.parameters.geometry, theta)
    t = model.table
    worst = 0.0
    for e in range(N_ELEMENTS):
        local = v[t.dofs[e, :t.n_local[e]]]
        rate = A[e, :, :t.n_local[e]] @ local
        rate[0] += model.sun_rotation_coefficient[e] * sun_rotation
        rows = 1 if t.kind[e] == 0 else 2
        worst = max(worst, np.max(np.abs(rate[:rows])))
    # gap rates are lengths per radian of output; the motion moves points by up to ~1 m/rad
    assert worst < 1e-12


def test_rigid_motion_moves_gaps_when_the_sun_is_held():
    """The check above is not vacuous: holding the sun, the same motion loads the meshes'
    drive flanks and opens their back flanks at the same rate."""
    model = build_model()
    A, _ = model.geometry_at(0.3)
    v, _ = rigid_mechanism_motion(model.parameters.geometry, 0.3)
    r_bs = model.parameters.geometry.sun_base_radius
    for group, sign in (("sun_planet_mesh", -1), ("sun_planet_back_flank", 1)):
        mesh = ELEMENT_GROUPS[group]
        rates = [A[e, 0, :5] @ v[model.table.dofs[e, :5]] for e in range(mesh.start, mesh.stop)]
        assert np.allclose(rates, sign * 81 * r_bs, rtol=1e-12)


# -- 2. no errors, no load -------------------------------------------------------------------
def test_no_errors_no_load_gives_zero_te():
    result = quasistatic_te(load=0.0)
    assert np.max(np.abs(result.te)) < 1e-14


# -- 3. no errors, load ----------------------------------------------------------------------
def test_no_errors_under_load_te_is_wind_up_only():
    result = quasistatic_te()
    te = result.te
    assert te.mean() < 0  # the carrier lags under a resisting load
    assert np.ptp(te) < 1e-3 * abs(te.mean())  # only the meshing ripple remains


def test_wind_up_scales_as_the_palmgren_law():
    """With the linear elements made rigid, every force law is P = (C delta)^(10/9) and the
    contact pattern is load-independent, so TE(lambda T) = lambda^0.9 TE(T) exactly."""
    stiff = ContactStiffness(sun_support_n_per_mm=1.23e9, sun_planet_mesh_n_per_mm=1.58e9)
    params = ReducerParameters(stiffness=stiff, regularisation_translation=1e-6, regularisation_rotation=1e-9)
    te1 = quasistatic_te(parameters=params, load=392.0, steps=4).te
    te2 = quasistatic_te(parameters=params, load=784.0, steps=4).te
    exponent = np.log(te2 / te1) / np.log(2.0)
    assert np.allclose(exponent, 0.9, atol=2e-4)
    # with the real (linear) first stage the law is a little stiffer than P^0.9 only
    real = np.log(quasistatic_te(load=784.0, steps=4).te / quasistatic_te(load=392.0, steps=4).te) / np.log(2)
    assert np.all((real > 0.9) & (real < 0.91))


# -- 4. equilibrium --------------------------------------------------------------------------
@pytest.mark.parametrize("errors", [None, asymmetric_errors()], ids=["ideal", "with-errors"])
def test_input_torque_times_ratio_equals_load(errors):
    result = quasistatic_te(errors=errors)
    input_torque = result.input_torque()
    assert np.allclose(input_torque * 81, 784.0, rtol=1e-6)


def test_input_torque_times_ratio_equals_a_negative_load():
    """Driven the other way, the back flanks carry the load, and the sun's torque turns sign."""
    result = quasistatic_te(errors=asymmetric_errors(), load=-784.0)
    assert np.allclose(result.input_torque() * 81, -784.0, rtol=1e-6)
    assert result.element_forces("sun_planet_mesh").max() == 0.0  # the drive flanks are open


# -- both directions -------------------------------------------------------------------------
def test_te_of_a_reversed_load_is_the_mirror_image():
    """No errors: the reducer is its own mirror image about the x axis (the pins, planets and
    discs sit symmetrically, the back flank mirrors the drive flank), which maps carrier
    angle theta to -theta and a load T to -T.  So TE(-T) at theta is -TE(T) at -theta; and
    turning the input the other way records the revolution at -theta, so that
    TE(-T, -w) = -TE(T, w) sample by sample (the grid of a negative speed is the mirrored one)."""
    forward = quasistatic_te(load=784.0)
    reverse = quasistatic_te(load=-784.0)
    mirrored = np.roll(forward.te[::-1], 1)  # TE(T) at -theta_k = theta_{n - k}
    scale = np.abs(forward.te).max()
    assert np.max(np.abs(reverse.te + mirrored)) < 1e-9 * scale
    backwards = solve_quasistatic(build_model(operating=OperatingPoint(load_torque=-784.0, output_speed_rpm=-15.0)),
                                  steps_per_crank_rev=STEPS)
    assert np.allclose(backwards.output_angle, -forward.output_angle)
    assert np.max(np.abs(backwards.te + forward.te)) < 1e-9 * scale
    assert np.all(backwards.time >= 0) and backwards.time[1] > 0


def test_dynamic_te_driven_backwards_is_the_mirror_image():
    """The mirror symmetry holds for the dynamics too: inertia, dampers and the run-in are
    mirrored with the motion."""
    n = 0.02
    forward = solve_dynamic(build_model(), steps_per_crank_rev=STEPS, run_in_revolutions=n)
    backwards = solve_dynamic(build_model(operating=OperatingPoint(load_torque=-784.0, output_speed_rpm=-15.0)),
                              steps_per_crank_rev=STEPS, run_in_revolutions=n)
    assert np.max(np.abs(backwards.te + forward.te)) < 1e-6 * np.abs(forward.te).max()


def test_backlash_shifts_a_reversed_load_by_its_kinematic_angle_and_leaves_the_forward_one():
    """Equal backlash j on the three meshes: under a forward load the back flanks stay open
    and nothing changes; under a reversed load the carrier turns on by j / (81 r_bs) before
    they close (holding the sun, a carrier rotation moves every back-flank gap by
    81 r_bs, the check above), and nothing else changes."""
    backlash = ErrorSet.from_dict({"sun_planet_backlash": {"clearance_um": 10.0}})
    r_bs = RVGeometry().sun_base_radius
    for load, shift in ((784.0, 0.0), (-784.0, 10e-6 / (81 * r_bs))):
        free = quasistatic_te(load=load, steps=4).te
        loose = quasistatic_te(errors=backlash, load=load, steps=4).te
        assert np.max(np.abs(loose - free - shift)) < 1e-6 * np.abs(free).max()


def test_results_do_not_depend_on_the_regularisation():
    base = quasistatic_te(errors=asymmetric_errors()).te
    params = ReducerParameters(regularisation_translation=1.0, regularisation_rotation=1e-3)
    stiffer = quasistatic_te(errors=asymmetric_errors(), parameters=params).te
    assert np.max(np.abs(stiffer - base)) * ARCSEC_PER_RAD < 1e-5


def test_dynamic_results_do_not_depend_on_where_newton_starts():
    """The predictor is only Newton's starting point: from the parabola through the last
    displacements or from the Newmark predictor, each time step converges to the same
    point, to the Newton tolerance (steps below xtol = 1e-14 m)."""
    model = build_model(None, asymmetric_errors())
    runs = {name: solve_dynamic(model, steps_per_crank_rev=100, run_in_revolutions=0.02, predictor=name)
            for name in PREDICTORS}
    start, newmark = runs["extrapolation"], runs["newmark"]
    assert start.newton_iterations.sum() != newmark.newton_iterations.sum()  # the starts do differ
    assert np.max(np.abs(start.te - newmark.te)) < 1e-11  # rad


# -- 5. superposition ------------------------------------------------------------------------
def test_superposition_at_small_errors_and_high_load():
    cam = ErrorSet.from_dict({"cam_eccentricity": {"magnitude_um": 0.3, "phase_deg": [[90, 270, 0], [270, 180, 90]]}})
    hole = ErrorSet.from_dict({"carrier_hole": {"magnitude_um": 0.3, "phase_deg": [60, 300, 180]}})
    both = ErrorSet.from_dict({**cam.to_dict(), **hole.to_dict()})
    base = quasistatic_te().te
    d_cam = quasistatic_te(errors=cam).te - base
    d_hole = quasistatic_te(errors=hole).te - base
    d_both = quasistatic_te(errors=both).te - base
    scale = np.max(np.abs(d_cam + d_hole))
    assert scale > 1e-9  # the errors do move the TE
    assert np.max(np.abs(d_both - (d_cam + d_hole))) < 0.05 * scale


# -- 6. solvers agree at low speed (at rated speed: test_dynamic_values.py) ------------------
def test_dynamic_equals_quasistatic_at_low_speed():
    model = build_model(None, asymmetric_errors(0.5), OperatingPoint(output_speed_rpm=0.15))
    dynamic = solve_dynamic(model, steps_per_crank_rev=STEPS).te
    static = solve_quasistatic(model, steps_per_crank_rev=STEPS).te
    assert np.max(np.abs(dynamic - static)) * ARCSEC_PER_RAD < 1e-3


# -- 7. relabelling --------------------------------------------------------------------------
def test_swapping_the_discs_with_their_errors_changes_no_metric():
    errors = asymmetric_errors()
    original = te_metrics(quasistatic_te(errors=errors).te)
    geometry = RVGeometry(disc_phases=(math.pi, 0.0))
    swapped = te_metrics(quasistatic_te(errors=errors.swap_discs(), parameters=ReducerParameters(geometry=geometry)).te)
    for key in ("te_max_abs_arcsec", "te_p2p_arcsec", "te_mean_arcsec", "te_rms_arcsec"):
        assert swapped[key] == pytest.approx(original[key], rel=1e-9, abs=1e-9)
    # and the errors matter: without the swap of the errors the metrics change
    unswapped = te_metrics(quasistatic_te(errors=errors, parameters=ReducerParameters(geometry=geometry)).te)
    assert abs(unswapped["te_p2p_arcsec"] - original["te_p2p_arcsec"]) > 1e-4
