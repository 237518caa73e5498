"""The dynamic solver against known solutions.

* the project's Newmark step (its predictor and update kernels, with its (gamma, beta)
  of :func:`newmark_coefficients`) on a linear single-DOF oscillator: the per-step
  amplitude ratio and phase are the eigenvalue of the scheme's amplification matrix,
  written out here from Newmark's defining relations; for a = 0 the phase is the
  trapezoidal rule's 2 atan(Omega / 2) and nothing decays; for a > 0 the high modes
  decay by (1 - a) / (1 + a) a step and slow ones by exp(-pi a Omega) a cycle;
* the inertial load at speed: each disc's contacts (cam bearings and pins) supply
  m R_e (39 w)^2 towards the centre;
* the first torsional frequency against the Rayleigh quotient of the static deflection
  shape, from the hand-written tangent stiffness and the masses;
* the rated-speed difference from the quasi-static TE against the quasi-static
  response to the inertial loads of the steady motion.
"""

import math

import numpy as np
import pytest
import scipy.linalg

import _reference_model as reference
from rvmodel import ARCSEC_PER_RAD, OperatingPoint, ReducerParameters, build_model
from rvmodel.reducer.elements import N_DOF, N_ELEMENTS
from rvmodel.numerics.lanes import LANES
from rvmodel.solvers import solve_dynamic, solve_quasistatic, static_equilibrium
from rvmodel.solvers.dynamic import _newmark_predictor, _newmark_update, newmark_coefficients

STEPS = 16  # per crank revolution


# -- Newmark-beta on x'' + x = 0 -------------------------------------------------------------
def project_newmark(a, big_omega, n_steps):
    """x'' + w^2 x = 0 (w = 1, x0 = 1, v0 = 0) stepped by the dynamic solver's own kernels:
    the predictor sets the step's acceleration as c0 q + const, the (here linear) Newton
    solve finds q, the update sets v and a.  Every lane runs the same oscillator."""
    gamma, beta = newmark_coefficients(a)
    dt = big_omega
    c0, c1 = 1 / (beta * dt * dt), gamma / (beta * dt)
    alive = np.ones(LANES, np.bool_)
    q, v, acc = np.ones((1, LANES)), np.zeros((1, LANES)), -np.ones((1, LANES))
    q_prev, acc_const, vel_const = np.empty((1, LANES)), np.empty((1, LANES)), np.empty((1, LANES))
    deviation = np.zeros(LANES)
    x = [1.0]
    for _ in range(n_steps):
        _newmark_predictor(alive, q, v, acc, np.zeros(1), c0, c1, dt, gamma, beta, q_prev, acc_const, vel_const)
        q[:] = -acc_const / (c0 + 1.0)  # m (c0 q + acc_const) + k q = 0, m = k = 1
        _newmark_update(alive, q, q_prev, v, acc, c0, dt, gamma, beta, np.ones(1), deviation)
        x.append(q[0, 0])
    assert np.all(q == q[:, :1])  # the lanes agree
    return np.array(x)


def amplification_eigenvalue(a, big_omega):
    """The principal eigenvalue of Newmark's amplification matrix for x'' + x = 0, from
    x1 = x0 + dt v0 + dt^2 ((1/2 - beta) a0 + beta a1), v1 = v0 + dt ((1 - gamma) a0 +
    gamma a1), a1 = -x1, with gamma = 1/2 + a and beta = (1 + a)^2 / 4."""
    gamma, beta = 0.5 + a, (1 + a) ** 2 / 4
    dt = big_omega
    implicit = np.array([[1, 0, -beta * dt * dt], [0, 1, -gamma * dt], [1, 0, 1]])
    explicit = np.array([[1, dt, (0.5 - beta) * dt * dt], [0, 1, (1 - gamma) * dt], [0, 0, 0]])
    eigenvalues = np.linalg.eigvals(np.linalg.solve(implicit, explicit))
    return eigenvalues[np.argmax(np.abs(eigenvalues))]


def step_ratio_and_phase(x):
    """Spectral radius r and phase p per step of a sampled free vibration: it obeys
    x_n+1 = 2 r cos(p) x_n - r^2 x_n-1 (least squares over every step)."""
    (c1, c2), *_ = np.linalg.lstsq(np.column_stack([x[1:-1], x[:-2]]), x[2:], rcond=None)
    r = math.sqrt(-c2)
    return r, math.acos(max(-1.0, min(1.0, c1 / (2 * r))))


def test_newmark_coefficients_are_the_damped_family():
    assert newmark_coefficients(0.05) == pytest.approx((0.55, 0.275625), abs=1e-15)
    assert newmark_coefficients(0.0) == (0.5, 0.25)  # average acceleration


@pytest.mark.parametrize("a", [0.0, 0.05, 0.1])
@pytest.mark.parametrize("big_omega", [0.05, 0.3, 1.0])
def test_newmark_step_has_the_schemes_amplitude_decay_and_period(a, big_omega):
    """Omega = w dt.  Period elongation T_num / T - 1 = Omega / p - 1 and amplitude
    ratio per cycle r^(2 pi / p) of the project's step, against the amplification matrix."""
    n_steps = int(10 * 2 * math.pi / big_omega)  # ten cycles
    r, p = step_ratio_and_phase(project_newmark(a, big_omega, n_steps))
    eigenvalue = amplification_eigenvalue(a, big_omega)
    rho, phase = abs(eigenvalue), abs(math.atan2(eigenvalue.imag, eigenvalue.real))
    assert r == pytest.approx(rho, rel=1e-10)
    assert p == pytest.approx(phase, rel=1e-9)
    elongation, decay = big_omega / p - 1, r ** (2 * math.pi / p)
    assert elongation == pytest.approx(big_omega / phase - 1, rel=1e-6)
    assert decay == pytest.approx(rho ** (2 * math.pi / phase), rel=1e-8)
    if a == 0:  # the trapezoidal rule: no decay, tan(p / 2) = Omega / 2
        assert r == pytest.approx(1.0, abs=1e-12)
        assert p == pytest.approx(2 * math.atan(big_omega / 2), rel=1e-9)
    else:
        assert decay < 1
        if big_omega < 0.1:  # numerical damping ratio a Omega / 2 to first order
            assert decay == pytest.approx(math.exp(-math.pi * a * big_omega), rel=1e-4)


@pytest.mark.parametrize("a", [0.02, 0.05, 0.1])
def test_newmark_damps_the_unresolved_modes_by_the_schemes_limit(a):
    """Omega >> 1 (the contact modes at the coarse steps the analyses take): the
    amplification matrix tends to the double real root -(1 - a) / (1 + a)."""
    x = project_newmark(a, 1e4, 40)
    # a double root lambda: x_n+1 = 2 lambda x_n - lambda^2 x_n-1
    (c1, c2), *_ = np.linalg.lstsq(np.column_stack([x[1:-1], x[:-2]]), x[2:], rcond=None)
    limit = -(1 - a) / (1 + a)
    assert c1 / 2 == pytest.approx(limit, rel=1e-6)
    assert -c2 == pytest.approx(limit**2, rel=1e-6)


# -- the inertial load at speed --------------------------------------------------------------
def disc_contact_force(q, parts, j):
    """Resultant (N, fixed frame) of the cam-bearing and pin forces on disc j at q, from
    the hand-written elements ``parts`` (:func:`_reference_model.elements`)."""
    y = reference.disc(j)
    total = np.zeros(2)
    for key, law, rows, constant in parts:
        if key[0] in ("cam_bearing", "pin_contact") and rows[:, y:y + 2].any():
            # the element's generalised force on the disc is rows^T f; on the disc it pushes back
            total -= rows[:, y:y + 2].T @ reference.element_force(law, rows, constant, q)
    return total


def test_disc_contacts_carry_the_centripetal_load_at_speed():
    """At 150 rpm (10x rated) each disc orbits at 39 w on R_e: its cam bearings and pins
    (both carry it; at rated load about 40 % and 60 %) supply m R_e (39 w)^2 = 637 N
    towards the centre, beside 6.5 kN of load-sharing forces.  Over the recorded
    revolution (every fourth time step), with the disc's own deviation acceleration
    (second differences of the record, which is every time step) removed.  No element dampers: the dampers of the
    rotating deflections add a few per cent of drag (measured 2.8 %) that the elastic
    forces do not show."""
    model = build_model(ReducerParameters(damping_ratio=0.0), operating=OperatingPoint(output_speed_rpm=150.0))
    result = solve_dynamic(model, steps_per_crank_rev=STEPS, resolution_tolerance_arcsec=None)
    assert result.time_steps_per_crank_rev == STEPS
    dt = result.time[1] - result.time[0]
    orbit_speed = 39 * model.carrier_speed
    centripetal = model.mass[11] * reference.ECCENTRICITY * orbit_speed**2
    assert centripetal == pytest.approx(636.9, abs=0.1)
    radial, tangential = [[], []], [[], []]
    for n in range(1, len(result.q) - 1, 4):
        theta = result.output_angle[n]
        parts = reference.elements(theta)
        for j in range(2):
            y = reference.disc(j)
            deviation_acceleration = (result.q[n + 1, y:y + 2] - 2 * result.q[n, y:y + 2]
                                      + result.q[n - 1, y:y + 2]) / dt**2
            inertial = disc_contact_force(result.q[n], parts, j) - model.mass[y] * deviation_acceleration
            radial[j].append(-inertial @ reference.unit(reference.chi(theta, j)))
            tangential[j].append(inertial @ reference.normal(reference.chi(theta, j)))
    for j in range(2):
        assert np.mean(radial[j]) == pytest.approx(centripetal, rel=2e-4)  # measured 4e-5
        assert abs(np.mean(tangential[j])) < 5e-4 * centripetal  # measured 1.1e-4


# -- the first torsional mode ----------------------------------------------------------------
@pytest.mark.parametrize("load_inertia", [0.0, 0.5])
def test_first_torsional_frequency_is_the_rayleigh_estimate(load_inertia):
    """The mode dominated by carrier rotation, from the model's tangent and mass matrix,
    against the Rayleigh quotient w^2 = phi^T K phi / phi^T M phi of the static deflection
    shape under a carrier torque (phi = K^-1 e_carrier), K the Hessian of the
    hand-written potential at rated load.  An upper bound, 1.5 % above without a load
    inertia (the mode mixes with a disc mode at 2.11 kHz), 3e-6 with 0.5 kg m^2."""
    model = build_model(operating=OperatingPoint(load_inertia=load_inertia))
    q, _ = static_equilibrium(model, 0.0)
    A, b = model.geometry_at(0.0)
    F, K = np.empty(N_DOF), np.empty((N_DOF, N_DOF))
    model.internal(q, np.zeros(N_DOF), 0.0, A, b, A * 0, b * 0, np.zeros(N_ELEMENTS), False, F, K)
    eigenvalues, shapes = scipy.linalg.eigh(K, np.diag(model.mass))
    torsional = np.argmax(np.abs(shapes[19]) * np.sqrt(model.mass[19]))
    frequency = math.sqrt(eigenvalues[torsional]) / (2 * math.pi)

    _, _, hessian = reference.potential(reference.static_state(784.0), np.zeros(N_DOF), reference.elements(0.0))
    phi = np.linalg.solve(hessian, np.eye(N_DOF)[19])
    rayleigh = math.sqrt(phi[19] / (phi @ (model.mass * phi))) / (2 * math.pi)
    assert frequency <= rayleigh * (1 + 1e-9)
    assert frequency == pytest.approx(rayleigh, rel=0.03)
    assert rayleigh == pytest.approx({0.0: 2212.5, 0.5: 282.94}[load_inertia], rel=1e-4)


# -- rated speed: dynamic against quasi-static -----------------------------------------------
def steady_motion_shift(model):
    """Quasi-static TE change (rad) at the first angle from the inertial loads of the
    steady motion: the d'Alembert loads -M a_nom of the orbits plus the centrifugal load
    of each body's deviation, which turns with its orbit (+m w^2 d on the crank centres,
    +m (39 w)^2 d on the disc centres), from the hand-written mechanism."""
    w = model.carrier_speed
    spin = np.zeros(N_DOF)
    for i in range(3):
        spin[reference.crank(i):reference.crank(i) + 2] = w**2
    for j in range(2):
        spin[reference.disc(j):reference.disc(j) + 2] = (39 * w) ** 2
    orbits = -model.mass * model.nominal_acceleration(0.0)
    still = reference.static_state(784.0)
    q = still
    for _ in range(3):  # the deviation's own load is 1e-3 of the orbits': a fixed point
        q = reference.static_state(784.0, external=orbits + model.mass * spin * q)
    return q[19] - still[19]


@pytest.fixture(scope="module")
def rated():
    """Dynamic and quasi-static runs at rated speed and load, with and without element dampers."""
    runs = {}
    for zeta in (0.05, 0.0):
        model = build_model(ReducerParameters(damping_ratio=zeta))
        runs[zeta] = (model, solve_dynamic(model, steps_per_crank_rev=STEPS).te,
                      solve_quasistatic(model, steps_per_crank_rev=STEPS).te)
    return runs


def test_rated_speed_difference_is_the_inertial_shift(rated):
    """Without element dampers the dynamic TE is the quasi-static one shifted by the
    steady motion's inertial loads: -1.893e-3 arcsec (mean difference measured
    -1.895e-3); what is left is the meshing ripple's dynamics (2e-4 arcsec p2p)."""
    model, dynamic, static = rated[0.0]
    shift = steady_motion_shift(model) * ARCSEC_PER_RAD
    assert shift == pytest.approx(-1.893e-3, abs=2e-6)
    difference = (dynamic - static) * ARCSEC_PER_RAD
    assert np.mean(difference) == pytest.approx(shift, rel=0.01)
    assert np.ptp(difference) < 0.3 * abs(shift)


def test_rated_speed_difference_with_dampers(rated):
    """The default dampers add 6 % (the drag of the rotating deflections, measured mean
    -2.006e-3 arcsec, max |difference| 2.16e-3 at 16 steps per crank revolution and
    2.52e-3 at 400): within a small factor of the undamped shift, and inertia does act."""
    model, dynamic, static = rated[0.05]
    shift = steady_motion_shift(model) * ARCSEC_PER_RAD
    difference = (dynamic - static) * ARCSEC_PER_RAD
    assert 1.0 < np.mean(difference) / shift < 1.15
    assert abs(shift) < np.max(np.abs(difference)) < 1.5 * abs(shift)
