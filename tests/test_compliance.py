"""Compliance outside the contacts: the beam estimates, the series law and what it does."""

import doctest

import numpy as np
import pytest

from rvmodel import ErrorSet, OperatingPoint, ReducerParameters, build_model, solve_quasistatic
from rvmodel.reducer import compliance
from rvmodel.reducer.compliance import (ComplianceDimensions, carrier_torsional_stiffness, crank_bending_compliance,
                                crank_bending_stiffness)
from rvmodel.reducer.elements import ELEMENT_GROUPS, N_DOF, N_ELEMENTS
from rvmodel.metrics import ARCMIN_PER_RAD
from rvmodel.reducer.parameters import OutsideCompliance
from rvmodel.solvers.torsion import solve_torsion, torsion_load_path
from rvmodel.study.torsion import torsion_figures

COMPLIANT = ReducerParameters.from_dict({"compliance": "rv80e_estimate"})


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(compliance)
    assert attempted > 0 and failures == 0


def test_mohr_integral_matches_the_closed_form_of_a_uniform_beam():
    """Cams as thin as the journals: a uniform, simply supported beam with two equal loads
    at a from its supports deflects under each by P a^2 (3 L - 4 a) / (6 E I)."""
    d = ComplianceDimensions(cam_radius=8e-3)
    a = d.bearing_to_cam + 0.5 * d.cam_width
    span = 2 * d.bearing_to_cam + 2 * d.cam_width
    ei = d.young_modulus * np.pi * d.journal_radius**4 / 4
    c11, c12 = crank_bending_compliance(d)
    assert c11 + c12 == pytest.approx(a**2 * (3 * span - 4 * a) / (6 * ei), rel=1e-6)
    # a single load at a: P a^2 b^2 / (3 E I L)
    b = span - a
    assert c11 == pytest.approx(a**2 * b**2 / (3 * ei * span), rel=1e-6)


def test_carrier_stiffness_is_the_pillar_formula():
    d = ComplianceDimensions()
    bend = 12 * d.young_modulus * np.pi * d.pillar_radius**4 / 4 / d.pillar_length**3
    shear = 0.9 * d.shear_modulus * np.pi * d.pillar_radius**2 / d.pillar_length
    expected = 6 * d.pillar_circle_radius**2 / (1 / bend + 1 / shear)
    assert carrier_torsional_stiffness(d) == pytest.approx(expected, rel=1e-12)


def test_the_named_sets_and_bad_input():
    assert ReducerParameters.from_dict({}).compliance is None
    assert ReducerParameters.from_dict({"compliance": "contact_only"}).compliance is None
    estimate = COMPLIANT.compliance
    assert estimate.crank_bending_n_per_mm == pytest.approx(crank_bending_stiffness() * 1e-3)
    assert estimate.carrier_torsion_n_m_per_arcmin == pytest.approx(carrier_torsional_stiffness() / ARCMIN_PER_RAD)
    override = ReducerParameters.from_dict({"compliance": {"carrier_torsion_n_m_per_arcmin": 1000.0}}).compliance
    assert override.carrier_torsion_n_m_per_arcmin == 1000.0
    assert override.crank_bending_n_per_mm == estimate.crank_bending_n_per_mm
    with pytest.raises(ValueError, match=r"parameters.compliance: expected one of \['contact_only', 'rv80e_estimate'\]"):
        ReducerParameters.from_dict({"compliance": "stiff"})
    with pytest.raises(ValueError, match="parameters.compliance.crank_bending_n_per_mm"):
        OutsideCompliance(crank_bending_n_per_mm=-1.0, carrier_torsion_n_m_per_arcmin=1.0)


def test_cam_bearings_follow_the_series_law():
    """A cam bearing penetrated by p carries f with p = (Palmgren deflection at f) + f / k."""
    model = build_model(COMPLIANT)
    t = model.table
    cams = range(N_ELEMENTS)[ELEMENT_GROUPS["cam_bearing"]]
    assert all(t.series[e] > 0 for e in cams) and not np.any(np.delete(t.series, list(cams)))
    e = cams[0]
    k = COMPLIANT.compliance.crank_bending_si
    q = np.zeros(N_DOF)
    for p in (1e-7, 3e-6, 2e-5):
        q[2] = p  # crank 1 moves along x: its cam bearings penetrate by p
        f = model.element_forces(q, 0.0)[e]
        palmgren = f**0.9 / t.constant[e]
        assert palmgren + f / k == pytest.approx(p, rel=1e-12)


@pytest.mark.parametrize("damping", [False, True])
def test_tangent_is_exact_with_the_series_bearings(damping):
    from rvmodel.solvers import static_equilibrium
    model = build_model(COMPLIANT, ErrorSet.from_dict({"cam_bore_clearance": {"clearance_um": 1.0}}))
    theta = 0.3
    q, _ = static_equilibrium(model, theta)
    A, b = model.geometry_at(theta)
    rng = np.random.default_rng(2)
    Adot = rng.normal(size=A.shape) * 1e-3 * (A != 0)
    bdot = rng.normal(size=b.shape) * 1e-6
    m_eq = model.reduced_masses(A)
    c1 = 3e3
    v0 = rng.normal(size=N_DOF) * 1e-5

    def force(qq):
        F, K = np.empty(N_DOF), np.empty((N_DOF, N_DOF))
        energy = model.internal(qq, v0 + c1 * (qq - q), c1, A, b, Adot, bdot, m_eq, damping, F, K)
        return F, K, energy

    F0, K0, _ = force(q)
    for k in range(N_DOF):
        h = 1e-10 if model.length_scale[k] == 1.0 else 2e-9
        dq = np.zeros(N_DOF)
        dq[k] = h
        numeric = (force(q + dq)[0] - force(q - dq)[0]) / (2 * h)
        assert np.allclose(K0[:, k], numeric, rtol=1e-5, atol=1e-6 * np.abs(K0).max()), k
        if not damping:  # the energy is F's potential, which the line search descends
            slope = (force(q + dq)[2] - force(q - dq)[2]) / (2 * h)
            assert slope == pytest.approx(F0[k], rel=1e-5, abs=1e-6 * np.abs(F0).max()), k


def test_carrier_torsion_is_a_series_spring_at_the_output():
    """With the shafts made rigid, the carrier's torsion turns the flange by T / k_t more:
    the TE shifts by exactly that and nothing else moves."""
    stiff_shafts = ReducerParameters.from_dict({"compliance": {"crank_bending_n_per_mm": 1e15}})
    rigid = solve_quasistatic(build_model(), steps_per_crank_rev=4).te
    twisted = solve_quasistatic(build_model(stiff_shafts), steps_per_crank_rev=4).te
    shift = 784.0 / (stiff_shafts.compliance.carrier_torsion_n_m_per_arcmin * ARCMIN_PER_RAD)
    assert np.allclose(twisted - rigid, -shift, rtol=1e-6, atol=0)


def test_rigidity_falls_and_the_ideal_ripple_stays_small_and_periodic():
    figures = {}
    for name, parameters in (("contact_only", None), ("rv80e_estimate", COMPLIANT)):
        result = solve_torsion(build_model(parameters), torsion_load_path(784.0, 2), [0.0])
        figures[name] = torsion_figures(result.torque, result.twist[0], 784.0)
    assert (figures["rv80e_estimate"]["torsional_rigidity_n_m_per_arcmin"]
            < 0.95 * figures["contact_only"]["torsional_rigidity_n_m_per_arcmin"])
    steps = 16
    te = solve_quasistatic(build_model(COMPLIANT), steps_per_crank_rev=steps).te
    assert te.mean() < 0 and np.ptp(te) < 1e-3 * abs(te.mean())
    # the ideal reducer repeats every crank revolution (the carrier turns one pin pitch)
    assert np.max(np.abs(te[steps:] - te[:-steps])) < 1e-9 * abs(te.mean())
