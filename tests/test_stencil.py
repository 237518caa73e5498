"""Five-point stencil and its kink check, on functions with known derivatives."""

import doctest

import numpy as np
import pytest

from rvmodel.methods import stencil
from rvmodel.methods.stencil import (
    derivative_with_kink_check,
    five_point_derivative,
    five_point_points,
)


def quartic(t):
    return 3.0 * t**4 - 2.0 * t**3 + 0.5 * t**2 - 5.0 * t + 7.0


def quartic_prime(t):
    return 12.0 * t**3 - 6.0 * t**2 + t - 5.0


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(stencil)
    assert attempted > 0
    assert failures == 0


def test_points_are_symmetric_with_relative_step():
    points, h = five_point_points(-4.0, rel_step=0.01)
    assert h == pytest.approx(0.04)
    np.testing.assert_allclose(points, [-4.08, -4.04, -3.96, -3.92])


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"x": 0.0}, "x"),
        ({"x": np.nan}, "x"),
        ({"x": 1.0, "rel_step": 0.0}, "rel_step"),
        ({"x": 1.0, "rel_step": -0.1}, "rel_step"),
        ({"x": np.array([1.0, 2.0])}, "x"),
    ],
)
def test_points_reject_bad_input_naming_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        five_point_points(**kwargs)


def test_derivative_rejects_non_positive_step():
    with pytest.raises(ValueError, match="h must be"):
        five_point_derivative(0.0, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize("x", [-1.7, 0.3, 2.5])
def test_stencil_is_exact_for_a_quartic(x):
    points, h = five_point_points(x, rel_step=0.1)
    estimate = five_point_derivative(*quartic(points), h)
    assert estimate == pytest.approx(quartic_prime(x), rel=1e-9)


def test_stencil_error_is_fourth_order_on_sin():
    x = 1.0
    steps = np.array([0.16, 0.08, 0.04])
    errors = []
    for rel_step in steps:
        points, h = five_point_points(x, rel_step)
        errors.append(abs(five_point_derivative(*np.sin(points), h) - np.cos(x)))
    observed_orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(observed_orders, 4.0, atol=0.1)
    # and the leading term has the textbook constant: -h**4 f'''''(x) / 30
    h = steps[-1] * x
    assert errors[-1] == pytest.approx(h**4 * np.cos(x) / 30.0, rel=0.01)


def test_derivative_broadcasts_over_outputs_and_steps():
    x = np.array([0.5, 1.0, 2.0])
    h = 0.01 * x
    values = [np.exp(x + k * h) for k in (-2, -1, 1, 2)]
    estimate = five_point_derivative(*values, h)
    assert estimate.shape == (3,)
    # each element carries its own step: error h**4 e**x / 30 with h = 0.01 x
    np.testing.assert_allclose(estimate - np.exp(x), -h**4 * np.exp(x) / 30.0, rtol=0.01)


@pytest.mark.parametrize("x", [-1.7, 0.3, 2.5])
def test_kink_check_on_quartic_is_exact_and_reliable(x):
    result = derivative_with_kink_check(quartic, x, rel_step=0.1)
    assert result.derivative == pytest.approx(quartic_prime(x), rel=1e-9)
    assert result.derivative_half == pytest.approx(quartic_prime(x), rel=1e-9)
    assert abs(result.slope_jump) < 1e-9 * abs(quartic_prime(x))
    assert result.reliable is True


@pytest.mark.parametrize(
    "func, x",
    [(np.sin, 1.0), (np.exp, -3.0), (np.log, 0.5), (np.sin, 10.0), (lambda t: 1.0 / t, 2.0)],
)
def test_smooth_functions_are_reliable(func, x):
    result = derivative_with_kink_check(func, x)
    assert result.reliable is True


def test_straddled_absolute_value_is_flagged():
    x0 = 1.03  # inside the stencil [0.9, 1.1] around x = 1 with h = 0.05
    result = derivative_with_kink_check(lambda t: abs(t - x0), 1.0, rel_step=0.05)
    assert result.reliable is False
    # the same function away from its kink is piecewise linear: exact and reliable
    far = derivative_with_kink_check(lambda t: abs(t - x0), 2.0, rel_step=0.05)
    assert far.reliable is True
    assert far.derivative == pytest.approx(1.0, rel=1e-12)


def test_absolute_value_exactly_at_its_kink_is_flagged():
    # Symmetric stencils both return 0 here; only the slope jump sees the kink.
    result = derivative_with_kink_check(lambda t: abs(t - 1.0), 1.0)
    assert result.derivative == pytest.approx(0.0, abs=1e-12)
    assert result.derivative_half == pytest.approx(0.0, abs=1e-12)
    assert result.slope_jump == pytest.approx(2.0, rel=1e-9)
    assert result.reliable is False


@pytest.mark.parametrize("x", [0.92, 0.99, 1.0, 1.01, 1.05])
def test_max_of_two_lines_near_or_at_the_kink_is_flagged(x):
    # Two "peaks" swapping: 2t dominates for t > 1, 3 - t for t < 1.
    def two_peaks(t):
        return np.maximum(2.0 * t, 3.0 - t)

    result = derivative_with_kink_check(two_peaks, x, rel_step=0.05)
    assert result.reliable is False


def test_max_of_two_lines_far_from_the_kink_is_reliable():
    result = derivative_with_kink_check(lambda t: max(2.0 * t, 3.0 - t), 1.5)
    assert result.reliable is True
    assert result.derivative == pytest.approx(2.0, rel=1e-12)


def test_vectorized_func_gives_same_result_in_one_call():
    calls = []

    def vectorized_sin(t):
        calls.append(np.asarray(t).copy())
        return np.sin(t)

    scalar = derivative_with_kink_check(np.sin, 0.7)
    vector = derivative_with_kink_check(vectorized_sin, 0.7, vectorized=True)
    assert len(calls) == 1
    assert calls[0].shape == (7,)  # 8 stencil values share x +- h; plus the centre
    assert vector == scalar


def test_counts_seven_scalar_evaluations():
    abscissae = []

    def recording(t):
        abscissae.append(t)
        return t**2

    result = derivative_with_kink_check(recording, 2.0, rel_step=0.1)
    assert len(abscissae) == 7
    assert len(set(abscissae)) == 7
    assert result.derivative == pytest.approx(4.0, rel=1e-12)


def test_several_metrics_from_one_model_run_are_differentiated_elementwise():
    x0 = 1.02

    def metrics(t):
        return np.array([np.sin(t), abs(t - x0)])

    result = derivative_with_kink_check(metrics, 1.0)
    assert result.derivative.shape == (2,)
    assert result.derivative[0] == pytest.approx(np.cos(1.0), rel=1e-5)
    np.testing.assert_array_equal(result.reliable, [True, False])


def test_zero_derivative_uses_the_absolute_floor():
    result = derivative_with_kink_check(lambda t: 5.0, 3.0)
    assert result.derivative == 0.0
    assert result.reliable is True


def test_non_finite_metric_is_reported():
    with pytest.raises(ValueError, match="func returned non-finite"):
        derivative_with_kink_check(lambda t: np.nan if t > 1.0 else t, 1.0)


def test_wrong_vectorized_output_shape_is_reported():
    with pytest.raises(ValueError, match="func"):
        derivative_with_kink_check(lambda t: np.sum(t), 1.0, vectorized=True)


@pytest.mark.parametrize("kwargs, name", [({"rtol": -1.0}, "rtol"), ({"atol": -1.0}, "atol")])
def test_kink_check_rejects_negative_tolerances(kwargs, name):
    with pytest.raises(ValueError, match=name):
        derivative_with_kink_check(np.sin, 1.0, **kwargs)
