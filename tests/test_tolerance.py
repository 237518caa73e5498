"""Tolerance statistics and stacks, on analytic cases."""

import doctest
import warnings

import numpy as np
import pytest
from scipy.stats import norm

from rvmodel.methods import tolerance
from rvmodel.methods.tolerance import rss_stack, tolerance_summary, worst_case_stack


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(tolerance)
    assert attempted > 0
    assert failures == 0


@pytest.fixture(scope="module")
def normal_metric():
    mu, sigma, n = 20.0, 2.0, 1_000_000
    return mu, sigma, np.random.default_rng(20240611).normal(mu, sigma, n)


def test_normal_samples_reproduce_moments_and_percentiles(normal_metric):
    mu, sigma, samples = normal_metric
    n = samples.size
    s = tolerance_summary(samples, usl=mu + 3.0 * sigma)
    assert s.n == n
    # 4 standard errors of each estimator
    assert s.mean == pytest.approx(mu, abs=4 * sigma / np.sqrt(n))
    assert s.std == pytest.approx(sigma, abs=4 * sigma / np.sqrt(2 * n))
    assert s.p50 == pytest.approx(mu, abs=4 * 1.2533 * sigma / np.sqrt(n))
    # the 0.135 % / 99.865 % points of a normal are mu -+ 3 sigma; the standard
    # error of a quantile is sqrt(p (1 - p) / n) / pdf
    se_tail = np.sqrt(0.00135 * 0.99865 / n) / (norm.pdf(3.0) / sigma)
    assert s.p0_135 == pytest.approx(mu - 3 * sigma, abs=4 * se_tail)
    assert s.p99_865 == pytest.approx(mu + 3 * sigma, abs=4 * se_tail)


def test_normal_samples_reproduce_yield_ppm_and_cpk(normal_metric):
    mu, sigma, samples = normal_metric
    n = samples.size
    usl = mu + 3.0 * sigma
    s = tolerance_summary(samples, usl=usl)
    exact_ppm = 1e6 * norm.sf(3.0)  # 1349.9 ppm
    se_ppm = 1e6 * np.sqrt(norm.sf(3.0) / n)
    assert s.ppm_out_of_spec == pytest.approx(exact_ppm, abs=4 * se_ppm)
    assert s.yield_fraction == pytest.approx(1.0 - exact_ppm / 1e6, abs=4 * se_ppm / 1e6)
    assert s.ppm_out_of_spec == pytest.approx(1e6 * (1.0 - s.yield_fraction))
    # the fit only carries the error of mean and std: much tighter
    assert s.ppm_out_of_spec_normal == pytest.approx(exact_ppm, rel=0.02)
    assert s.cpk == pytest.approx(1.0, abs=0.005)
    # one-sided normal identity: ppm = 1e6 Phi(-3 Cpk)
    assert s.ppm_out_of_spec_normal == pytest.approx(1e6 * norm.cdf(-3.0 * s.cpk), rel=1e-9)


def test_summary_by_hand():
    s = tolerance_summary([2.0, 4.0, 4.0, 6.0], usl=5.0)
    assert s.mean == 4.0
    assert s.std == pytest.approx(np.sqrt(8.0 / 3.0))
    assert s.yield_fraction == 0.75
    assert s.ppm_out_of_spec == pytest.approx(250_000.0)
    assert s.cpk == pytest.approx(1.0 / (3.0 * np.sqrt(8.0 / 3.0)))
    assert s.p50 == 4.0
    row = s.as_dict()
    assert row["usl"] == 5.0 and row["n"] == 4


def test_a_sample_on_the_limit_is_in_spec():
    s = tolerance_summary([1.0, 2.0, 3.0], usl=3.0)
    assert s.yield_fraction == 1.0
    assert s.ppm_out_of_spec == 0.0


@pytest.mark.parametrize(
    "usl, cpk, ppm_normal, yield_fraction",
    [(10.0, np.inf, 0.0, 1.0), (5.0, 0.0, 0.0, 1.0), (4.0, -np.inf, 1e6, 0.0)],
)
def test_zero_spread_is_handled_without_warnings(usl, cpk, ppm_normal, yield_fraction):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = tolerance_summary(np.full(50, 5.0), usl=usl)
    assert s.std == 0.0
    assert s.cpk == cpk
    assert s.ppm_out_of_spec_normal == ppm_normal
    assert s.yield_fraction == yield_fraction
    assert s.p0_135 == s.p50 == s.p99_865 == 5.0


def test_constant_samples_with_round_off_in_the_mean_are_degenerate():
    # the mean of 0.1 repeated is not exactly 0.1, yet the spread is zero
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = tolerance_summary(np.full(7, 0.1), usl=1.0)
    assert s.std == 0.0 and s.cpk == np.inf


@pytest.mark.parametrize(
    "samples, usl, message",
    [
        ([1.0], 2.0, "at least 2"),
        ([[1.0, 2.0]], 2.0, "1-D"),
        ([1.0, np.nan], 2.0, "finite"),
        ([1.0, 2.0], np.inf, "usl"),
        ([1.0, 2.0], [2.0, 3.0], "usl"),
    ],
)
def test_summary_rejects_bad_input(samples, usl, message):
    with pytest.raises(ValueError, match=message):
        tolerance_summary(samples, usl)


def test_two_term_stacks_by_hand():
    S, t = [2.0, -1.0], [3.0, 4.0]  # contributions 6 and 4
    assert worst_case_stack(S, t) == 10.0
    assert worst_case_stack(S, t, nominal=1.5) == 11.5
    assert rss_stack(S, t) == pytest.approx(np.sqrt(52.0))
    assert rss_stack(S, t, nominal=1.5) == pytest.approx(1.5 + np.sqrt(52.0))


def test_worst_case_is_never_below_rss():
    rng = np.random.default_rng(7)
    for _ in range(500):
        n = rng.integers(1, 12)
        S = rng.normal(0.0, 5.0, n)
        t = rng.uniform(0.0, 3.0, n)
        nominal = rng.uniform(0.0, 10.0)
        assert worst_case_stack(S, t, nominal) >= rss_stack(S, t, nominal) - 1e-12


def test_single_term_stacks_coincide():
    assert worst_case_stack([-4.0], [0.5]) == rss_stack([-4.0], [0.5]) == 2.0


def test_rss_matches_monte_carlo_of_a_linear_metric():
    # tolerances are +-3 sigma by default, so RSS is the metric's +3 sigma point
    S = np.array([1.5, -0.8, 0.3])
    t = np.array([2.0, 5.0, 4.0])
    rng = np.random.default_rng(3)
    deviations = rng.normal(0.0, t / 3.0, size=(400_000, 3))
    metric_std = np.std(deviations @ S)
    assert rss_stack(S, t, result_sigmas=1.0) == pytest.approx(metric_std, rel=0.01)
    # uniform deviations over the band: sigma = t / sqrt(3)
    uniform = rng.uniform(-t, t, size=(400_000, 3))
    assert rss_stack(S, t, tolerance_sigmas=np.sqrt(3.0), result_sigmas=1.0) == pytest.approx(
        np.std(uniform @ S), rel=0.01
    )


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        (([1.0, 2.0], [1.0]), {}, "shape"),
        (([1.0], [-1.0]), {}, "non-negative"),
        (([], []), {}, "non-empty"),
        (([np.nan], [1.0]), {}, "sensitivities"),
        (([1.0], [1.0], np.nan), {}, "nominal"),
    ],
)
def test_stacks_reject_bad_input(args, kwargs, message):
    for stack in (worst_case_stack, rss_stack):
        with pytest.raises(ValueError, match=message):
            stack(*args, **kwargs)


def test_rss_rejects_bad_sigma_counts():
    with pytest.raises(ValueError, match="tolerance_sigmas"):
        rss_stack([1.0], [1.0], tolerance_sigmas=0.0)
    with pytest.raises(ValueError, match="result_sigmas"):
        rss_stack([1.0], [1.0], result_sigmas=-1.0)
