"""Rare-event yield and tolerance allocation on problems with closed forms."""

import doctest

import numpy as np
import pytest
from scipy.stats import norm, truncnorm, uniform

from rvmodel.methods import allocation, rare_event
from rvmodel.methods.allocation import MET_WITHIN, allocate, allocate_verified, relative_cost, smoothed_probability
from rvmodel.methods.rare_event import (equivalent_cpk, form, importance_sampling, probability_interval,
                                         to_physical, to_standard)


def test_docstring_examples_run():
    for module in (rare_event, allocation):
        failures, attempted = doctest.testmod(module)
        assert attempted > 0 and failures == 0


def test_gaussian_tail_at_1e_5_within_its_interval():
    level = norm.isf(1e-5)
    direction = np.array([0.6, 0.8, 0.0])          # a plane at distance `level` from the origin

    def margin(u):
        return (u @ direction - level)[:, None]

    u_star, beta = form(lambda u: margin(u)[:, 0], start=np.array([1.0, 1.0, 1.0]))
    assert beta == pytest.approx(level, rel=1e-6)
    np.testing.assert_allclose(u_star, level * direction, atol=1e-4)
    result = importance_sampling(margin, [u_star], n_samples=2000, seed=3)
    low, high = probability_interval(result.probability, result.cov, 0.95)
    assert low[0] <= 1e-5 <= high[0]
    assert result.cov[0] < 0.1
    assert result.probability[1] == result.probability[0]   # the joint of one limit is that limit


def test_joint_probability_of_two_limits_from_one_sample():
    a, b = norm.isf(1e-4), norm.isf(2e-4)

    def margins(u):
        return np.column_stack([u[:, 0] - a, -u[:, 1] - b])

    exact = np.array([1e-4, 2e-4, 1 - (1 - 1e-4) * (1 - 2e-4)])
    # eight independent samples of 4,000 pooled: the mean within its 99 % interval, and
    # every sample as efficient as a plain two-centre mixture (CoV about 0.05)
    results = [importance_sampling(margins, [[a, 0.0], [0.0, -b]], n_samples=4000, seed=seed) for seed in range(8)]
    mean = np.mean([r.probability for r in results], axis=0)
    standard_error = np.sqrt(np.mean([(r.cov * r.probability) ** 2 for r in results], axis=0) / len(results))
    assert np.all(np.abs(mean - exact) <= norm.isf(0.005) * standard_error)
    assert max(r.cov.max() for r in results) < 0.06


def test_a_sample_that_could_not_be_evaluated_counts_as_failed():
    """A model run that did not converge has margin +inf: out of spec, not an error; NaN is refused."""
    level = norm.isf(1e-3)

    def margins(u, unevaluated=None):
        m = (u[:, 0] - level)[:, None].copy()
        if unevaluated is not None:
            m[unevaluated(u)] = unevaluated.value
        return m

    plain = importance_sampling(margins, [[level, 0.0]], n_samples=500, seed=4)
    lost = lambda u: np.abs(u[:, 1]) > 2.0                      # about 5 % of the sample
    lost.value = np.inf
    with_failed = importance_sampling(lambda u: margins(u, lost), [[level, 0.0]], n_samples=500, seed=4)
    u = with_failed.u
    extra = lost(u) & (u[:, 0] <= level)                        # newly failed: unevaluated and inside the limit
    assert extra.sum() > 0
    assert with_failed.n_failed[0] == plain.n_failed[0] + extra.sum()
    assert with_failed.probability[0] == pytest.approx(plain.probability[0] + with_failed.weights[extra].sum() / 500)
    lost.value = np.nan
    with pytest.raises(ValueError, match="finite or \\+inf"):
        importance_sampling(lambda u: margins(u, lost), [[level, 0.0]], n_samples=500, seed=4)


def test_the_defensive_share_bounds_the_weights_of_an_unforeseen_failure_mode():
    """Two failure modes, u_0 > a (P = 1e-4, the design point found) and u_0 < -t (P = 1e-2,
    on the other side of the origin, not found).  The plain mixture around +a never reaches
    the second mode: its estimate is a hundredth of the truth with a narrow interval.  The
    defensive share draws from the input density itself: the pooled estimate of eight samples
    is unbiased within its interval, and no weight exceeds 1 / defensive."""
    a, t = norm.isf(1e-4), norm.isf(1e-2)

    def margins(u):
        return np.maximum(u[:, :1] - a, -u[:, :1] - t)

    exact = 1e-4 + 1e-2
    plain = [importance_sampling(margins, [[a, 0.0]], 4000, seed, defensive=0.0) for seed in range(8)]
    assert all(r.probability[0] < 0.05 * exact and r.cov[0] < 0.05 for r in plain)   # confidently wrong
    guarded = [importance_sampling(margins, [[a, 0.0]], 4000, seed, defensive=0.1) for seed in range(8)]
    assert max(r.weights.max() for r in guarded) <= 1 / 0.1
    mean = np.mean([r.probability[0] for r in guarded])
    standard_error = np.sqrt(np.mean([(r.cov[0] * r.probability[0]) ** 2 for r in guarded]) / len(guarded))
    assert abs(mean - exact) <= norm.isf(0.005) * standard_error
    with pytest.raises(ValueError, match="defensive"):
        importance_sampling(margins, [[a, 0.0]], n_samples=10, seed=1, defensive=1.0)


def test_bounded_inputs_through_the_isoprobabilistic_transform():
    marginals = [uniform(0, 15), truncnorm(-1.0, 7.0 / 3.0, loc=3.0, scale=3.0), norm(0.0, 1.5)]
    u = np.clip(np.random.default_rng(0).standard_normal((1000, 3)) * 3, -6, 6)
    x = to_physical(u, marginals)
    assert x[:, 0].min() >= 0 and x[:, 0].max() <= 15 and x[:, 1].min() >= 0 and x[:, 1].max() <= 10
    np.testing.assert_allclose(to_standard(x, marginals), u, atol=1e-6)
    # P(x0 > 14.9) for uniform(0, 15) = 1/150, by importance sampling in standard space
    level = norm.isf(0.1 / 15)
    result = importance_sampling(lambda v: to_physical(v, marginals)[:, :1] - 14.9, [[level, 0, 0]], 2000, seed=2)
    assert abs(result.probability[0] * 150 - 1) < 3 * result.cov[0]
    assert equivalent_cpk(0.1 / 15) == pytest.approx(level / 3)


def test_form_without_a_failure_point():
    u_star, beta = form(lambda u: -1.0 - np.sum(u**2, axis=1), start=np.zeros(2))
    assert u_star is None and beta == np.inf


# -- allocation --------------------------------------------------------------------------

A = np.array([2.0, 1.0, 0.5, 1.5])
SIGMA = np.array([1.0, 2.0, 1.0, 0.5])
W = np.array([1.0, 2.0, 1.0, 3.0])
LIMIT = 12.0


def closed_form_scales(target):
    """s_i = c (w_i / (a_i sigma_i)**2)**(1/3), sum (a_i sigma_i s_i)**2 = (U / z)**2."""
    shape = (W / (A * SIGMA) ** 2) ** (1 / 3)
    c = LIMIT / norm.isf(target) / np.sqrt(np.sum((A * SIGMA * shape) ** 2))
    return c * shape


def linear_probability(scales):
    return norm.sf(LIMIT / np.sqrt(np.sum((A * SIGMA * scales) ** 2)))


@pytest.mark.parametrize("target", [2.7e-3, 1e-4])
def test_allocation_of_a_linear_stack_matches_the_closed_form(target):
    result = allocate(linear_probability, W, target, bounds=(0.05, 20.0))
    assert result.feasible
    np.testing.assert_allclose(result.scales, closed_form_scales(target), rtol=0.01)
    assert result.probability == pytest.approx(target, rel=0.01)
    assert result.cost == pytest.approx(relative_cost(closed_form_scales(target), W), rel=1e-3)
    assert result.path.shape[1] == 2 + len(W) and result.path[0, 0] == 1.0


def test_allocation_on_a_fixed_sample_within_a_few_per_cent():
    """The workflow's estimator: a fixed-seed sample, smoothed indicator."""
    z = np.random.default_rng(11).standard_normal((50_000, len(W))) * SIGMA

    def sampled(scales):
        return smoothed_probability(((z * scales) @ A - LIMIT)[:, None] / LIMIT, 0.01)

    target = 2.7e-3
    result = allocate(sampled, W, target, bounds=(0.05, 20.0))
    np.testing.assert_allclose(result.scales, closed_form_scales(target), rtol=0.04)
    # and its ppm, checked in closed form
    assert linear_probability(result.scales) == pytest.approx(target, rel=0.1)


def linear_probability_and_gradient(scales):
    """P = Phi(-U / sigma), sigma**2 = sum (a_i sigma_i s_i)**2, and dP/ds."""
    sigma = np.sqrt(np.sum((A * SIGMA * scales) ** 2))
    z = LIMIT / sigma
    return norm.sf(z), norm.pdf(z) * z / sigma**2 * (A * SIGMA) ** 2 * scales


@pytest.mark.parametrize("target", [2.7e-3, 1e-4])
def test_allocation_with_the_exact_gradient_converges_to_the_closed_form(target):
    result = allocate(linear_probability, W, target, bounds=(0.05, 20.0), gradient=linear_probability_and_gradient)
    assert result.feasible and result.converged and "optimum found" in result.message
    np.testing.assert_allclose(result.scales, closed_form_scales(target), rtol=0.01)
    assert result.iterations < 40


def test_allocation_on_a_fixed_sample_with_its_gradient():
    """The workflow's estimator with its exact gradient: converged, the closed form within a few per cent."""
    z = np.random.default_rng(11).standard_normal((50_000, len(W))) * SIGMA

    def sampled(scales):
        margins = ((z * scales) @ A - LIMIT)[:, None] / LIMIT
        return smoothed_probability(margins, 0.01, (z * A / LIMIT)[:, None, :])

    result = allocate(lambda s: sampled(s)[0], W, 2.7e-3, bounds=(0.05, 20.0), gradient=sampled)
    assert result.converged and sampled(result.scales)[0] == pytest.approx(2.7e-3, rel=1e-3)
    # an optimum of the sampled problem: Lagrange's condition, w_i / s_i**2 = lambda dP/ds_i
    multipliers = W / result.scales**2 / sampled(result.scales)[1]
    assert np.ptp(multipliers) < 0.01 * multipliers.mean()
    # the optimum is flat: the sample sets the scales to a few per cent, the cost and the
    # true probability closer
    closed = closed_form_scales(2.7e-3)
    assert result.cost == pytest.approx(relative_cost(closed, W), rel=0.01)
    assert linear_probability(result.scales) == pytest.approx(2.7e-3, rel=0.1)
    np.testing.assert_allclose(result.scales, closed, rtol=0.1)


def test_smoothed_probability_gradient_matches_differences():
    z = np.random.default_rng(2).standard_normal((2000, 3))

    def margins(theta):   # two limits, so that the larger margin switches between them
        return np.column_stack([z @ theta - 2.0, z[:, 0] * theta[0] - 1.5]) / 2.0

    theta = np.array([1.0, 0.5, 0.7])
    gradients = np.stack([z / 2.0, np.column_stack([z[:, 0], 0 * z[:, 0], 0 * z[:, 0]]) / 2.0], axis=1)
    p, g = smoothed_probability(margins(theta), 0.05, gradients)
    step = 1e-6
    numeric = [(smoothed_probability(margins(theta + step * e), 0.05) -
                smoothed_probability(margins(theta - step * e), 0.05)) / (2 * step) for e in np.eye(3)]
    np.testing.assert_allclose(g, numeric, rtol=1e-5, atol=1e-9)
    assert p == smoothed_probability(margins(theta), 0.05)


def test_an_optimisation_stopped_early_says_it_did_not_converge():
    result = allocate(linear_probability, W, 2.7e-3, bounds=(0.05, 20.0), max_iterations=2)
    assert not result.converged and result.iterations == 2
    assert result.message.startswith("NOT CONVERGED")


def test_infeasible_target_says_so():
    result = allocate(linear_probability, W, 1e-9, bounds=(0.9, 2.0))   # P_f(0.9) = 3.5e-6
    assert not result.feasible and "infeasible" in result.message
    assert result.probability == pytest.approx(linear_probability(np.full(4, 0.9)))


def exact_verification(true_probability):
    """A verification that knows the truth: its estimate and a zero-width interval."""
    return lambda scales, k: (true_probability(scales),) * 3 + (0.0,)


def test_a_surrogate_optimistic_by_a_constant_factor_is_corrected_in_one_round():
    """The surrogate sees a third of the failures: uncorrected, the widths fail three times
    the target; one correction aims it at a third of the target, and the answer is the
    closed form's for the true probability."""
    target = 2.7e-3
    rounds = allocate_verified(lambda s: linear_probability(s) / 3, exact_verification(linear_probability), W, target,
                               bounds=(0.05, 20.0))
    assert len(rounds) == 2
    assert rounds[0].probability == pytest.approx(3 * target, rel=0.02)
    assert rounds[1].surrogate_target == pytest.approx(target / 3, rel=0.02)
    np.testing.assert_allclose(rounds[-1].result.scales, closed_form_scales(target), rtol=0.01)
    assert rounds[-1].probability <= target * (1 + MET_WITHIN)
    assert rounds[-1].result.cost > rounds[0].result.cost


def test_a_surrogate_that_misses_part_of_one_contribution_converges_on_the_truth():
    """A surrogate blind to 30 % of the third type's effect: its error grows as the widths
    move, so one ratio is not enough; the rounds close in on the target from above."""
    blind = A * np.array([1.0, 1.0, 0.7, 1.0])

    def surrogate(scales):
        return norm.sf(LIMIT / np.sqrt(np.sum((blind * SIGMA * scales) ** 2)))

    target = 1e-4
    rounds = allocate_verified(surrogate, exact_verification(linear_probability), W, target, max_corrections=4,
                               bounds=(0.05, 20.0))
    verified = [r.probability for r in rounds]
    assert verified[0] > 1.5 * target and len(rounds) >= 3
    assert all(b < a for a, b in zip(verified, verified[1:]))
    assert verified[-1] <= target * (1 + MET_WITHIN) and verified[-1] > 0.9 * target
    # without the corrections the same widths miss the target
    once = allocate_verified(surrogate, exact_verification(linear_probability), W, target, max_corrections=0,
                             bounds=(0.05, 20.0))
    assert len(once) == 1 and once[0].probability == verified[0]


def test_a_pessimistic_surrogate_or_no_failure_seen_keeps_the_first_answer():
    target = 2.7e-3
    pessimistic = allocate_verified(lambda s: 3 * linear_probability(s), exact_verification(linear_probability), W,
                                    target, bounds=(0.05, 20.0))
    assert len(pessimistic) == 1 and pessimistic[0].probability < target / 2
    unseen = allocate_verified(linear_probability, lambda s, k: (0.0, 0.0, 1e-3, np.inf), W, target,
                               bounds=(0.05, 20.0))
    assert len(unseen) == 1


def test_a_verification_too_noisy_to_act_on_is_not_chased():
    """A verified estimate above the target but with a CoV of 0.9 (a few large weights) does
    not move the surrogate's target; one of CoV 0.2 does."""
    target = 2.7e-3
    noisy = allocate_verified(lambda s: linear_probability(s) / 3,
                              lambda s, k: (linear_probability(s), 0.0, 3 * linear_probability(s), 0.9), W, target,
                              bounds=(0.05, 20.0))
    assert len(noisy) == 1 and noisy[0].probability > 2 * target
    sure = allocate_verified(lambda s: linear_probability(s) / 3,
                             lambda s, k: (linear_probability(s), 0.6 * linear_probability(s),
                                           1.4 * linear_probability(s), 0.2), W, target, bounds=(0.05, 20.0))
    assert len(sure) == 2


def test_allocate_verified_refuses_a_negative_number_of_corrections():
    with pytest.raises(ValueError, match="max_corrections"):
        allocate_verified(linear_probability, exact_verification(linear_probability), W, 1e-3, max_corrections=-1)


def test_the_defensive_share_is_a_crude_sample_of_its_own():
    """The samples drawn from the defensive component are draws of the input density: their
    failure fraction is a crude estimate, here of a half-space, within its binomial spread."""
    beta = 1.5
    result = importance_sampling(lambda u: (u[:, 0] - beta)[:, None], [np.array([beta, 0.0])], 4000, 3,
                                 defensive=0.5)
    crude = result.failed[result.from_density, -1]
    assert abs(crude.size - 2000) < 150
    p = norm.sf(beta)
    assert abs(crude.mean() - p) < 3 * np.sqrt(p * (1 - p) / crude.size)
    assert result.probability[-1] == pytest.approx(p, rel=3 * result.cov[-1])
    # without the defensive share nothing is drawn from the density
    assert not importance_sampling(lambda u: (u[:, 0] - beta)[:, None], [np.array([beta, 0.0])], 100, 3,
                                   defensive=0.0).from_density.any()
