"""The compiled kernels' numerical building blocks: the inverse 18th root of the
Palmgren law, the block factorisation of the tangent, and the Newton stop (chord finish)."""

import numpy as np
import pytest

from rvmodel import ErrorSet, build_model, solve_quasistatic
from rvmodel.reducer.laws import inverse_root18, root18_guess, ROOT18_GUESS_ERROR, force_law, palmgren_contact, power16
from rvmodel.numerics.linalg import factor_tangent, solve_factored_tangent, solve_dense
from rvmodel.numerics.newton import newton_workspace
from rvmodel.reducer.elements import N_DOF, N_ELEMENTS, PALMGREN
from rvmodel.numerics.jit import kernel


@kernel()
def _roots(x):
    """x^(-1/18) and the law's x^(1/9) = x (x^(-1/18))^16, as the kernels compute them."""
    inverse, ninth = np.empty_like(x), np.empty_like(x)
    for i in range(x.shape[0]):
        y = inverse_root18(x[i])
        inverse[i] = y
        ninth[i] = x[i] * power16(y)
    return inverse, ninth


def _check_roots(x):
    ninth_reference = np.cbrt(np.cbrt(x))  # x^(1/9) to about one ulp
    inverse, ninth = _roots(x)
    eps = np.finfo(float).eps
    # against 1 / sqrt(x^(1/9)), itself good to about 2 ulp
    assert np.max(np.abs(inverse * np.sqrt(ninth_reference) - 1.0)) < 6 * eps
    # the 16th power multiplies the root's relative error by 16 (and rounds four times)
    assert np.max(np.abs(ninth / ninth_reference - 1.0)) < 40 * eps


def test_inverse_root18_is_correct_to_a_few_ulp():
    """Over far more than the physical range of C g (N^0.9; about 1e-20 to 1e7), against
    cbrt(cbrt(x)), which is good to about one ulp (x ** (1/9) is not: the rounding of
    1/9 grows with |log x|)."""
    _check_roots(np.logspace(-250, 250, 200_001))
    # and around every power of two, where the bit-level guess changes slope
    edges = np.ldexp(1.0, np.arange(-60, 61))
    _check_roots(np.concatenate([edges * (1 - 1e-15), edges, edges * (1 + 1e-15)]))


@kernel()
def _guesses(x):
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = root18_guess(x[i])
    return out


def test_root18_guess_is_within_its_bound():
    """The guess that the two series steps of inverse_root18 start from: its error bound
    is what makes two steps enough.  Its pattern repeats every 18 binades; these are 1,000."""
    x = np.ldexp(1.0, -500) * 2.0 ** np.linspace(0.0, 1000.0, 2_000_001)
    error = np.abs(_guesses(x) * x ** (1.0 / 18.0) - 1.0)
    assert error.max() < ROOT18_GUESS_ERROR
    assert error.max() > 0.9 * ROOT18_GUESS_ERROR  # the bound is the guess's, not a loose one


def test_palmgren_force_law_and_its_derivatives():
    constant, p = 3.7e9, 2.3e-6
    f, fp, fpp = force_law(PALMGREN, constant, p)
    assert f == pytest.approx((constant * p) ** (10 / 9), rel=1e-15)
    h = 1e-6 * p
    assert fp == pytest.approx((force_law(PALMGREN, constant, p + h)[0]
                                - force_law(PALMGREN, constant, p - h)[0]) / (2 * h), rel=1e-8)
    assert fpp == pytest.approx((force_law(PALMGREN, constant, p + h)[1]
                                 - force_law(PALMGREN, constant, p - h)[1]) / (2 * h), rel=1e-7)


def _tangent(model, theta, q, damping):
    A, b = model.geometry_at(theta)
    F = np.empty(N_DOF)
    K = np.empty((N_DOF, N_DOF))
    if damping:
        Adot, bdot = model.geometry_at(theta + 1e-3)
        v = np.linspace(-1e-3, 1e-3, N_DOF)
        model.internal(q, v, 2.0e4, A, b, (Adot - A) * 10, (bdot - b) * 10, model.reduced_masses(A), True, F, K)
        K += np.diag(model.mass) * 4e7  # the Newmark mass term
    else:
        model.internal(q, np.zeros(N_DOF), 0.0, A, b, A * 0, b * 0, np.zeros(N_ELEMENTS), False, F, K)
    return K


@pytest.fixture(scope="module")
def loaded_state():
    model = build_model(errors=ErrorSet.from_dict({
        "cam_bore_clearance": {"clearance_um": 2.0},
        "carrier_hole": {"magnitude_um": 3.0, "phase_deg": [60, 300, 180]},
        "pin_radial": {"deviation_um": list(np.sin(np.arange(40)))}}))
    result = solve_quasistatic(model, steps_per_crank_rev=8)
    return model, result


@pytest.mark.parametrize("damping", [False, True])
def test_block_factorisation_solves_the_model_tangent(loaded_state, damping):
    model, result = loaded_state
    _, _, groups, crank_system, _ = newton_workspace(N_DOF)
    rng = np.random.default_rng(7)
    for k in (0, 37, 101, 250):
        K = _tangent(model, result.output_angle[k], result.q[k], damping)
        assert factor_tangent(K, groups, crank_system)
        for _ in range(3):  # one factorisation serves several right-hand sides
            y = rng.normal(size=N_DOF)
            x = np.empty(N_DOF)
            solve_factored_tangent(groups, crank_system, y, x)
            exact = np.linalg.solve(K, y)
            assert np.max(np.abs(x - exact)) <= 1e-10 * np.max(np.abs(exact))


def test_block_factorisation_refuses_a_crank_system_that_needs_pivoting():
    """A vanishing pivot in the natural order: factor_tangent says so (the Newton loop
    then solves by partial pivoting), instead of returning a wrong factorisation."""
    rng = np.random.default_rng(3)
    K = np.eye(N_DOF)
    K[2, 2] = 0.0  # crank 1 x: its own stiffness vanishes, its coupling to crank 1 y does not
    K[2, 3] = K[3, 2] = 1.0
    K[0, 2] = K[2, 0] = K[11, 5] = K[5, 11] = 1e-4  # some coupling to the eliminated groups
    _, _, groups, crank_system, _ = newton_workspace(N_DOF)
    assert not factor_tangent(K, groups, crank_system)
    y = rng.normal(size=N_DOF)
    x = np.empty(N_DOF)
    assert solve_dense(K, y, x)
    assert np.allclose(K @ x, y, atol=1e-12)


@pytest.mark.parametrize("steps", [8, 32])
def test_quasistatic_points_are_converged_to_the_newton_tolerance(steps):
    """The chord steps and the contraction estimate stop the Newton-chord iteration
    early; check that a full Newton step from every recorded point is within twice
    xtol (1e-14 m).  Random pin errors bring many contacts to the verge of touching,
    where the Palmgren tangent changes fastest: a first chord step accepted on its
    estimate left 1.5e-13 m here once."""
    rng = np.random.default_rng(20240601)
    model = build_model(errors=ErrorSet.from_dict({
        "pin_radial": {"deviation_um": rng.normal(0.0, 1.0, 40).tolist()},
        "pin_pitch": {"deviation_um": rng.normal(0.0, 1.0, 40).tolist()},
        "pin_radius": {"deviation_um": rng.normal(0.0, 0.5, 40).tolist()},
        "carrier_hole": {"magnitude_um": 3.0, "phase_deg": [60, 300, 180]}}))
    result = solve_quasistatic(model, steps_per_crank_rev=steps)
    worst = 0.0
    for theta, q in zip(result.output_angle, result.q):
        K = _tangent(model, theta, q, False)
        step = np.linalg.solve(K, -model.static_residual(q, theta))
        worst = max(worst, np.max(np.abs(step) * model.length_scale))
    assert worst < 2e-14


@kernel()
def _contact(constant, p, m_eq, zeta, ramp_depth):
    return palmgren_contact(constant, p, m_eq, zeta, ramp_depth, True)


@pytest.mark.parametrize("p", [0.3e-7, 2.3e-6])  # inside and beyond the damping ramp
def test_palmgren_contact_damper_is_the_documented_law(p):
    """c = 2 zeta sqrt(fp m_eq) s(p / ramp), s the smoothstep, and dc/dp its derivative,
    although the kernel computes them from powers of x^(-1/18) with no division."""
    constant, m_eq, zeta, ramp = 3.7e9, 0.41, 0.03, 1e-7
    f, fp, c, dc = _contact(constant, p, m_eq, zeta, ramp)
    assert (f, fp) == pytest.approx(force_law(PALMGREN, constant, p)[:2], rel=1e-14)

    def damper(pp):
        x = min(pp / ramp, 1.0)
        return 2 * zeta * np.sqrt(force_law(PALMGREN, constant, pp)[1] * m_eq) * x * x * (3 - 2 * x)

    assert c == pytest.approx(damper(p), rel=1e-13)
    h = 1e-5 * p
    assert dc == pytest.approx((damper(p + h) - damper(p - h)) / (2 * h), rel=1e-7)
