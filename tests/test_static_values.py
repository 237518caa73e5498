"""The static model's values, pinned by derivations written in the tests.

The wind-up and the tangent stiffness are compared with the hand-written reducer of
``_reference_model`` (gaps from rigid-body kinematics, force laws written out again,
equilibrium as the minimum of the potential energy), which shares no code with the
model; the catalogue stiffness with its closed form; the mass estimate with volumes
worked out by hand.  A factor-two error in any stiffness, mass or law fails here.
"""

import math

import numpy as np
import pytest

import _reference_model as reference
from rvmodel import ARCSEC_PER_RAD, ContactStiffness, OperatingPoint, ReducerParameters, RVGeometry, build_model
from rvmodel.reducer.elements import ELEMENT_GROUPS, N_DOF, N_ELEMENTS
from rvmodel.reducer.parameters import BodyInertia, MassEstimateAssumptions, estimate_inertia, STEEL_DENSITY
from rvmodel.solvers import solve_quasistatic, static_equilibrium
from rvmodel.study.stiffness import catalogue_stiffness, load_sweep

RATED = 784.0  # N m


@pytest.fixture(scope="module")
def model():
    return build_model()


@pytest.fixture(scope="module")
def rated_run(model):
    return solve_quasistatic(model, steps_per_crank_rev=8)


@pytest.fixture(scope="module")
def reference_state():
    return reference.static_state(RATED, theta_c=0.0)


# -- the wind-up at rated load ---------------------------------------------------------------
def test_wind_up_at_rated_load_equals_the_hand_solved_mechanism(rated_run, reference_state):
    """111.81 arcsec: the carrier's rotation under 784 N m with every element law and the
    load sharing solved by hand.  The model's TE at the first angle is that rotation to
    the solvers' tolerance; its mean over the revolution carries the meshing ripple
    (2e-4 of it)."""
    wind_up = reference_state[reference.CARRIER + 2] * ARCSEC_PER_RAD
    assert wind_up == pytest.approx(-111.8103, abs=1e-4)  # the number the hand solve gives
    te = rated_run.te * ARCSEC_PER_RAD
    assert te[0] == pytest.approx(wind_up, rel=1e-9)
    assert te.mean() == pytest.approx(wind_up, rel=1e-3)


@pytest.mark.parametrize("theta_c", [0.0, 0.37, 1.9])
def test_every_deflection_equals_the_hand_solved_mechanism(model, theta_c):
    """Not only the carrier: each of the 20 deviations (crank rotations, disc and
    carrier translations) is the hand solution's, at angles where other pins carry."""
    expected = reference.static_state(RATED, theta_c=theta_c)
    q, _ = static_equilibrium(model, theta_c)
    assert np.max(np.abs(q - expected)) < 1e-9 * np.max(np.abs(expected))


def test_tangent_stiffness_equals_the_hand_hessian(model, reference_state):
    """The Newton tangent at rated load is the Hessian of the hand-written potential."""
    q, _ = static_equilibrium(model, 0.0)
    A, b = model.geometry_at(0.0)
    F = np.empty(N_DOF)
    K = np.empty((N_DOF, N_DOF))
    model.internal(q, np.zeros(N_DOF), 0.0, A, b, A * 0, b * 0, np.zeros(N_ELEMENTS), False, F, K)
    _, gradient, hessian = reference.potential(reference_state, np.zeros(N_DOF), reference.elements(0.0))
    assert np.max(np.abs(K - hessian)) < 1e-9 * np.max(np.abs(hessian))
    assert np.max(np.abs(F - gradient)) < 1e-9 * np.max(np.abs(gradient))  # the internal forces too


def model_element_index(key):
    """The model's element number of a reference element (its order: sun support, three
    meshes, three crank bearings, cam bearings disc by disc, 40 pins per disc, carrier; the
    model's back flanks, which the hand solution has not, follow its meshes)."""
    name, *at = key
    first = ELEMENT_GROUPS[name].start
    if name == "cam_bearing":
        return first + 3 * at[1] + at[0]
    if name == "pin_contact":
        return first + 40 * at[0] + at[1]
    return first + (at[0] if at else 0)


def test_hand_mechanism_shares_the_load_as_the_model_does(model, reference_state):
    """Element by element, the forces of the hand solution at rated load (mesh, bearings,
    the pins that carry) are the model's element forces, and the meshes balance the load:
    3 meshes x R_bs x 81 = T."""
    q, _ = static_equilibrium(model, 0.0)
    forces = model.element_forces(q, 0.0)
    by_hand = np.zeros(N_ELEMENTS)
    for key, law, rows, constant in reference.elements(0.0):
        by_hand[model_element_index(key)] = np.linalg.norm(reference.element_force(law, rows, constant,
                                                                                 reference_state))
    assert np.max(np.abs(forces - by_hand)) < 1e-8 * forces.max()  # the back flanks open: 0 in both
    pins = ELEMENT_GROUPS["pin_contact"].start
    assert 15 < np.count_nonzero(by_hand[pins:pins + 40]) < 25  # about half of each disc's pins carry
    sun_base_radius = reference.MODULE * reference.Z_SUN / 2 * math.cos(reference.PRESSURE_ANGLE)
    assert by_hand[ELEMENT_GROUPS["sun_planet_mesh"]].sum() * sun_base_radius * 81 == pytest.approx(RATED, rel=1e-6)


# -- the catalogue's torsional rigidity ------------------------------------------------------
def test_catalogue_over_secant_stiffness_has_the_palmgren_closed_form():
    """With the linear elements made rigid, the wind-up is theta(T) = c T^0.9, so the
    catalogue slope (T/2) / (theta(T) - theta(T/2)) over the secant T / theta(T) is
    0.5 / (1 - 2^-0.9) = 1.0773, whatever c is."""
    closed_form = 0.5 / (1 - 2**-0.9)
    rigid_linear = ContactStiffness(sun_support_n_per_mm=1.23e9, sun_planet_mesh_n_per_mm=1.58e9)
    table = load_sweep(ReducerParameters(stiffness=rigid_linear), fractions=[0.0, 0.5, 1.0], steps_per_crank_rev=4)
    ratio = catalogue_stiffness(table, RATED) / table["secant_stiffness_n_m_per_arcmin"].iloc[-1]
    assert closed_form == pytest.approx(1.0773, abs=1e-4)
    assert ratio == pytest.approx(closed_form, rel=1e-6)
    # the real, linear first stage is part of the compliance: the ratio moves towards 1
    table = load_sweep(fractions=[0.0, 0.5, 1.0], steps_per_crank_rev=4)
    real = catalogue_stiffness(table, RATED) / table["secant_stiffness_n_m_per_arcmin"].iloc[-1]
    assert 1.0 < real < closed_form - 1e-4


# -- masses and inertias ---------------------------------------------------------------------
def cylinder(radius_mm, length_mm, offset_mm=0.0):
    """Mass (kg) and polar inertia (kg m^2) of a steel cylinder, offset from the axis."""
    mass = STEEL_DENSITY * math.pi * radius_mm**2 * length_mm * 1e-9
    return mass, mass * (0.5 * radius_mm**2 + offset_mm**2) * 1e-6


def test_mass_estimate_equals_the_volumes_worked_by_hand():
    """Each body from its parts in mm (dimensions of MassEstimateAssumptions and the
    geometry): sun blank r 14 x 7 and shaft r 6 x 60; crank: planet blank r 28 x 7, two
    cams r 11 x 12 at 1.5 off axis, two journals r 8 x 23; disc: blank r 73.5 x 12 less
    three crank bores r 14 and three pillar holes r 13 at R_dc, and a centre hole r 22;
    carrier: two plates r 62 x 22 less a bore r 25 and three crank holes r 12 at R_dc,
    plus three pillars r 12 x 26 at R_dc."""
    r_dc = reference.CRANK_AXIS_RADIUS * 1e3  # 41.94 mm
    sun = [cylinder(14, 7), cylinder(6, 60)]
    crank = [cylinder(28, 7), cylinder(11, 12, 1.5), cylinder(11, 12, 1.5), cylinder(8, 23), cylinder(8, 23)]
    disc = [cylinder(73.5, 12)] + [(-m, -j) for m, j in
                                   [cylinder(14, 12, r_dc)] * 3 + [cylinder(13, 12, r_dc)] * 3 + [cylinder(22, 12)]]
    carrier = [cylinder(62, 44), (-cylinder(25, 44)[0], -cylinder(25, 44)[1])] + \
              [(-m, -j) for m, j in [cylinder(12, 44, r_dc)] * 3] + [cylinder(12, 26, r_dc)] * 3

    def total(parts):
        return sum(p[0] for p in parts), sum(p[1] for p in parts)

    estimate = estimate_inertia(RVGeometry())
    assert estimate.sun_mass == pytest.approx(total(sun)[0], rel=1e-12)
    assert (estimate.crank_mass, estimate.crank_inertia) == pytest.approx(total(crank), rel=1e-12)
    assert (estimate.disc_mass, estimate.disc_inertia) == pytest.approx(total(disc), rel=1e-12)
    assert (estimate.carrier_mass, estimate.carrier_inertia) == pytest.approx(total(carrier), rel=1e-12)
    # the figures themselves, for the reader: kg and kg m^2
    assert estimate.sun_mass == pytest.approx(0.0871, abs=1e-4)
    assert estimate.disc_mass == pytest.approx(1.1314, abs=1e-4)
    assert estimate.carrier_inertia == pytest.approx(7.454e-3, abs=1e-6)


def test_mass_estimate_is_close_to_the_independent_one():
    """The independent estimate assumes other unstated dimensions; every figure is within
    25 % of it (the largest gaps: carrier inertia 21 %, sun 19 %), so a factor-2 error in
    a volume or a density fails."""
    estimate, other = estimate_inertia(RVGeometry()), BodyInertia.spec_reference()
    for name in BodyInertia.__dataclass_fields__:
        assert getattr(estimate, name) == pytest.approx(getattr(other, name), rel=0.25), name


def test_mass_estimate_follows_its_assumptions():
    """The density scales every figure; the model's mass matrix takes the estimate, and a
    load inertia adds to the carrier's rotation only."""
    light = estimate_inertia(RVGeometry(), MassEstimateAssumptions(density=STEEL_DENSITY / 2))
    steel = estimate_inertia(RVGeometry())
    for name in BodyInertia.__dataclass_fields__:
        assert getattr(light, name) == pytest.approx(getattr(steel, name) / 2, rel=1e-12)
    mass = build_model(operating=OperatingPoint(load_inertia=0.5)).mass
    assert mass.tolist() == ([steel.sun_mass] * 2 + [steel.crank_mass, steel.crank_mass, steel.crank_inertia] * 3
                             + [steel.disc_mass, steel.disc_mass, steel.disc_inertia] * 2
                             + [steel.carrier_mass, steel.carrier_mass, steel.carrier_inertia + 0.5])


# -- the theoretical motion's accelerations --------------------------------------------------
@pytest.mark.parametrize("theta_c", [0.0, 0.9])
def test_nominal_acceleration_is_centripetal_with_the_orbit_speeds(theta_c):
    """Crank centres circle at the carrier speed w on R_dc, disc centres at 39 w on R_e
    (the eccentric turns -39 times per carrier turn); both centripetal; nothing else
    accelerates (constant speeds)."""
    operating = OperatingPoint(output_speed_rpm=15.0)
    w = 15.0 * 2 * math.pi / 60
    expected = np.zeros(N_DOF)
    for i in range(3):
        x = reference.crank(i)
        expected[x:x + 2] = -reference.CRANK_AXIS_RADIUS * w**2 * reference.unit(theta_c + reference.CRANK_ANGLES[i])
    for j in range(2):
        y = reference.disc(j)
        expected[y:y + 2] = -reference.ECCENTRICITY * (39 * w) ** 2 * reference.unit(reference.chi(theta_c, j))
    got = build_model(operating=operating).nominal_acceleration(theta_c)
    assert np.max(np.abs(got - expected)) < 1e-12 * np.max(np.abs(expected))
    assert np.hypot(*got[11:13]) == pytest.approx(1.5e-3 * (39 * w) ** 2, rel=1e-12)  # 5.63 m/s^2
