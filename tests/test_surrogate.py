"""Polynomial-chaos surrogate: Ishigami's Sobol' indices, OpenTURNS' own indices, validation."""

import doctest

import numpy as np
import openturns as ot
import pytest
from scipy.stats import qmc

from rvmodel.methods import surrogate
from rvmodel.methods.surrogate import bootstrap_sobol, chaos_sobol, evaluate_chaos, fit_chaos, select_chaos, validate

A, B = 7.0, 0.1


def ishigami(x):
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices():
    """Analytic S1 and ST (Ishigami & Homma 1990; Sobol' & Levitan 1999)."""
    v1 = 0.5 * (1 + B * np.pi**4 / 5) ** 2
    v2 = A**2 / 8
    v13 = 8 * B**2 * np.pi**8 / 225
    variance = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / variance, np.array([v1 + v13, v2, v13]) / variance


@pytest.fixture(scope="module")
def ishigami_fit():
    x = qmc.Sobol(3, seed=5).random(1024) * 2 * np.pi - np.pi
    marginals = [ot.Uniform(-np.pi, np.pi)] * 3
    return x, marginals, select_chaos(x, ishigami(x), marginals, max_degree=14, q_norm=1.0)


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(surrogate)
    assert attempted > 0 and failures == 0


def test_ishigami_sobol_indices_within_0_02(ishigami_fit):
    x, marginals, chaos = ishigami_fit
    s1, st = chaos_sobol(chaos, [[0], [1], [2]])
    s1_exact, st_exact = ishigami_indices()
    np.testing.assert_allclose(s1, s1_exact, atol=0.02)
    np.testing.assert_allclose(st, st_exact, atol=0.02)
    assert chaos.loo_q2 > 0.99
    # a grouped index: inputs 0 and 1 together hold S1_0 + S1_1 + S_01 (= S1_0 + S1_1 here)
    s1_group, _ = chaos_sobol(chaos, [[0, 1]])
    assert s1_group[0] == pytest.approx(s1_exact[0] + s1_exact[1], abs=0.02)
    # on runs it did not see
    test = np.random.default_rng(3).uniform(-np.pi, np.pi, size=(500, 3))
    assert validate(ishigami(test), evaluate_chaos(chaos, test))["q2"] > 0.99


def test_bootstrap_interval_covers_the_exact_indices(ishigami_fit):
    x, _, chaos = ishigami_fit
    bands = bootstrap_sobol(chaos, x, ishigami(x), [[0], [1], [2]], n_bootstrap=40, seed=1)
    s1, st = chaos_sobol(chaos, [[0], [1], [2]])
    assert np.all(bands["st_low"] <= st + 1e-12) and np.all(st <= bands["st_high"] + 1e-12)
    assert np.all(bands["st_high"] - bands["st_low"] < 0.05)


def test_same_indices_as_openturns_on_the_same_basis():
    marginals = [ot.Uniform(0.0, 15.0), ot.TruncatedNormal(3.0, 3.0, 0.0, 10.0), ot.Normal(0.0, 1.5)]
    x = np.asarray(ot.JointDistribution(marginals).getSample(300))
    y = np.abs(x[:, 0] - 5.0) + 0.2 * x[:, 1] ** 2 + x[:, 0] * x[:, 2] / 10
    chaos = fit_chaos(x, y, marginals, degree=3)
    enumerate_function = ot.LinearEnumerateFunction(3)
    basis = ot.OrthogonalProductPolynomialFactory(marginals, enumerate_function)
    algo = ot.FunctionalChaosAlgorithm(x, y[:, None], ot.JointDistribution(marginals),
                                       ot.FixedStrategy(basis, enumerate_function.getBasisSizeFromTotalDegree(3)),
                                       ot.LeastSquaresStrategy())
    algo.run()
    indices = ot.FunctionalChaosSobolIndices(algo.getResult())
    s1, st = chaos_sobol(chaos, [[0], [1], [2]])
    np.testing.assert_allclose(s1, [indices.getSobolIndex(i) for i in range(3)], atol=1e-8)
    np.testing.assert_allclose(st, [indices.getSobolTotalIndex(i) for i in range(3)], atol=1e-8)
    new = np.asarray(ot.JointDistribution(marginals).getSample(20))
    np.testing.assert_allclose(evaluate_chaos(chaos, new), np.asarray(algo.getResult().getMetaModel()(new))[:, 0],
                               rtol=1e-8, atol=1e-8)


def test_bad_designs_are_refused():
    marginals = [ot.Uniform(0.0, 1.0)] * 2
    with pytest.raises(ValueError, match="terms"):
        fit_chaos(np.random.default_rng(0).uniform(size=(5, 2)), np.arange(5.0), marginals, degree=3)
    with pytest.raises(ValueError, match="finite"):
        fit_chaos(np.full((10, 2), np.nan), np.arange(10.0), marginals, degree=1)


def test_screening_buys_the_degree_the_interacting_inputs_need():
    # x0 and x1 interact at degree 4; x2..x5 are small and additive.  The full basis of degree 4
    # in six inputs (210 terms) exceeds half the 400 runs, so without screening the choice stops
    # at degree 3, which cannot hold x0**2 x1**2.
    x = np.random.default_rng(4).uniform(-1.0, 1.0, size=(400, 6))
    y = x[:, 0] + x[:, 1] + 2.0 * x[:, 0] ** 2 * x[:, 1] ** 2 + 0.05 * x[:, 2:].sum(axis=1)
    chaos = select_chaos(x, y, [ot.Uniform(-1.0, 1.0)] * 6, max_degree=4)
    interacting = (chaos.multi_indices > 0).sum(axis=1) > 1
    assert set(np.flatnonzero(chaos.multi_indices[interacting].any(axis=0))) == {0, 1}
    assert chaos.degree == 4 and chaos.loo_q2 > 0.9999
    # exact, for U(-1, 1): Var x = 1/3; with a = x**2 - 1/3 (Var a = 4/45),
    # 2 x0**2 x1**2 = 2 a0 a1 + (2/3)(a0 + a1) + 2/9
    main, pair = (2 / 3) ** 2 * 4 / 45, 4 * (4 / 45) ** 2
    variance = 2 / 3 + 2 * main + pair + 4 * 0.05**2 / 3
    _, st = chaos_sobol(chaos, [[0], [1], [2]])
    np.testing.assert_allclose(st, [(1 / 3 + main + pair) / variance] * 2 + [0.05**2 / 3 / variance], atol=1e-6)


@pytest.fixture(scope="module")
def ishigami_saltelli():
    """Ishigami on SALib's Saltelli design, N = 256 (1,280 runs)."""
    from rvmodel.methods import sobol
    problem = sobol.make_problem(["x1", "x2", "x3"], bounds=[[-np.pi, np.pi]] * 3)
    x = sobol.sample(problem, 256, seed=3)
    return x, ishigami(x), [ot.Uniform(-np.pi, np.pi)] * 3


def test_pick_freeze_correction_recovers_what_a_poor_chaos_misses(ishigami_saltelli):
    # a degree-2 chaos holds none of x3's interaction with x1 (its ST about 0); corrected by
    # the model's runs, every interval covers the exact index
    x, y, marginals = ishigami_saltelli
    chaos = fit_chaos(x, y, marginals, degree=2)
    _, st_exact = ishigami_indices()
    assert chaos_sobol(chaos, [[0], [1], [2]])[1][2] < 0.05
    result = surrogate.pick_freeze_sobol(chaos, x, y, [[0], [1], [2]], seed=0)
    assert np.all((result["st_low"] <= st_exact) & (st_exact <= result["st_high"]))
    assert result["st"][2] > 0.15


def test_pick_freeze_correction_of_a_good_chaos_is_tight(ishigami_saltelli):
    x, y, marginals = ishigami_saltelli
    chaos = fit_chaos(x, y, marginals, degree=6)
    s1_exact, st_exact = ishigami_indices()
    result = surrogate.pick_freeze_sobol(chaos, x, y, [[0], [1], [2]], seed=0)
    np.testing.assert_allclose(result["st"], st_exact, atol=0.03)
    np.testing.assert_allclose(result["s1"], s1_exact, atol=0.03)
    assert np.all(result["st_high"] - result["st_low"] < 0.1) and result["q2"] > 0.95
    # the control variate: its interval far narrower than with the poor chaos
    poor = surrogate.pick_freeze_sobol(fit_chaos(x, y, marginals, degree=2), x, y, [[0], [1], [2]], seed=0)
    assert np.all(result["st_high"] - result["st_low"] < 0.5 * (poor["st_high"] - poor["st_low"]))


def test_pick_freeze_refuses_a_design_not_in_the_saltelli_layout(ishigami_saltelli):
    x, y, marginals = ishigami_saltelli
    chaos = fit_chaos(x, y, marginals, degree=2)
    with pytest.raises(ValueError, match="Saltelli layout"):
        surrogate.pick_freeze_sobol(chaos, x[::-1], y[::-1], [[0], [1], [2]])
    with pytest.raises(ValueError, match="blocks of 5 rows"):
        surrogate.pick_freeze_sobol(chaos, x[:-1], y[:-1], [[0], [1], [2]])
