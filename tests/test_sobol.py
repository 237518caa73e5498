"""Sobol' indices through SALib, checked on functions with analytic indices."""

import doctest

import numpy as np
import pandas as pd
import pytest
from SALib.test_functions import Ishigami

from rvmodel.methods import sobol
from rvmodel.methods.sobol import (
    analyze,
    convergence_table,
    flag_disagreement,
    linear_variance_contribution,
    make_problem,
    sample,
)

# Ishigami-Homma, a = 7, b = 0.1, inputs uniform on [-pi, pi]
# (Saltelli et al. 2008, Global Sensitivity Analysis: The Primer, Wiley).
ISHIGAMI_S1 = [0.3139, 0.4424, 0.0]
ISHIGAMI_ST = [0.5576, 0.4424, 0.2437]
ISHIGAMI_S13 = 0.2437  # the only interaction: x1 with x3


@pytest.fixture(scope="module")
def ishigami_problem():
    return make_problem(["x1", "x2", "x3"], bounds=[[-np.pi, np.pi]] * 3)


@pytest.fixture(scope="module")
def ishigami_run(ishigami_problem):
    n_base = 2**12
    X = sample(ishigami_problem, n_base, seed=2024)
    return n_base, Ishigami.evaluate(X, A=7.0, B=0.1)


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(sobol)
    assert attempted > 0
    assert failures == 0


def test_ishigami_first_and_total_order(ishigami_problem, ishigami_run):
    _, Y = ishigami_run
    table = analyze(ishigami_problem, Y, n_resamples=500, seed=11)
    assert list(table.columns) == ["input", "S1", "S1_conf", "ST", "ST_conf"]
    assert table["input"].tolist() == ["x1", "x2", "x3"]
    np.testing.assert_allclose(table["S1"], ISHIGAMI_S1, atol=0.02)
    np.testing.assert_allclose(table["ST"], ISHIGAMI_ST, atol=0.02)
    # the bootstrap intervals cover the analytic values and are not absurdly wide
    assert np.all(np.abs(table["S1"] - ISHIGAMI_S1) <= table["S1_conf"])
    assert np.all(np.abs(table["ST"] - ISHIGAMI_ST) <= table["ST_conf"])
    assert np.all(table[["S1_conf", "ST_conf"]].to_numpy() < 0.1)


def test_ishigami_second_order(ishigami_problem):
    X = sample(ishigami_problem, 2**11, seed=7, second_order=True)
    assert X.shape == (2**11 * (2 * 3 + 2), 3)
    first, second = analyze(ishigami_problem, Ishigami.evaluate(X), second_order=True, n_resamples=200)
    np.testing.assert_allclose(first["ST"], ISHIGAMI_ST, atol=0.03)
    assert list(second.columns) == ["input_1", "input_2", "S2", "S2_conf"]
    pairs = list(zip(second["input_1"], second["input_2"]))
    assert pairs == [("x1", "x2"), ("x1", "x3"), ("x2", "x3")]
    np.testing.assert_allclose(second["S2"], [0.0, ISHIGAMI_S13, 0.0], atol=0.04)


def test_same_seed_same_design_and_different_seed_different_design(ishigami_problem):
    a = sample(ishigami_problem, 64, seed=5)
    b = sample(ishigami_problem, 64, seed=5)
    c = sample(ishigami_problem, 64, seed=6)
    assert a.tobytes() == b.tobytes()
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("seed", [0, 12345])
def test_analysis_is_byte_identical_for_the_same_seed(ishigami_problem, ishigami_run, seed):
    # seed=0 is the case SALib itself would leave unseeded
    _, Y = ishigami_run
    first = analyze(ishigami_problem, Y, n_resamples=100, seed=seed)
    again = analyze(ishigami_problem, Y, n_resamples=100, seed=seed)
    numbers = ["S1", "S1_conf", "ST", "ST_conf"]
    assert first[numbers].to_numpy().tobytes() == again[numbers].to_numpy().tobytes()
    other = analyze(ishigami_problem, Y, n_resamples=100, seed=seed + 1)
    # point estimates do not depend on the bootstrap, the intervals do
    assert first["S1"].to_numpy().tobytes() == other["S1"].to_numpy().tobytes()
    assert not np.array_equal(first["S1_conf"], other["S1_conf"])


def test_sample_does_not_modify_the_problem(ishigami_problem):
    before = {k: (list(v) if isinstance(v, list) else v) for k, v in ishigami_problem.items()}
    sample(ishigami_problem, 8, seed=1)
    assert ishigami_problem == before


GROUPED = make_problem(
    ["x1", "x2", "x3", "dummy"],
    bounds=[[-np.pi, np.pi]] * 4,
    groups=["g1", "g2", "g3", "g3"],
)


@pytest.mark.parametrize("second_order", [False, True])
@pytest.mark.parametrize("problem_name", ["plain", "grouped"])
def test_prefix_of_design_is_the_smaller_design(ishigami_problem, second_order, problem_name):
    problem = ishigami_problem if problem_name == "plain" else GROUPED
    n_factors = 3  # inputs of the plain problem, groups of the grouped one
    step = 2 * n_factors + 2 if second_order else n_factors + 2
    big = sample(problem, 2**8, seed=99, second_order=second_order)
    assert big.shape[0] == 2**8 * step
    for k in range(0, 8):
        small = sample(problem, 2**k, seed=99, second_order=second_order)
        assert np.array_equal(small, big[: 2**k * step]), f"prefix 2**{k} differs"


def test_design_blocks_follow_the_saltelli_layout(ishigami_problem):
    # block i: A_i, AB_i^1..AB_i^D (A_i with column j taken from B_i), B_i
    D = 3
    X = sample(ishigami_problem, 16, seed=3)
    blocks = X.reshape(16, D + 2, D)
    A, AB, B = blocks[:, 0], blocks[:, 1 : D + 1], blocks[:, D + 1]
    for j in range(D):
        expected = A.copy()
        expected[:, j] = B[:, j]
        assert np.array_equal(AB[:, j], expected)


def test_convergence_table_uses_nested_prefixes(ishigami_problem, ishigami_run):
    n_base, Y = ishigami_run
    table = convergence_table(ishigami_problem, Y, n_base, min_k=6, n_resamples=200, seed=4)
    assert list(table.columns) == ["n_base", "input", "S1", "S1_conf", "ST", "ST_conf"]
    assert sorted(set(table["n_base"])) == [2**k for k in range(6, 13)]
    assert len(table) == 7 * 3
    # the largest N is the full analysis, bit for bit
    full = analyze(ishigami_problem, Y, n_resamples=200, seed=4)
    last = table[table["n_base"] == n_base].reset_index(drop=True)
    pd.testing.assert_frame_equal(last.drop(columns="n_base"), full, check_exact=True)
    # each prefix is the analysis of the smaller design
    prefix = analyze(ishigami_problem, Y[: 2**8 * 5], n_resamples=200, seed=4)
    row = table[table["n_base"] == 2**8].reset_index(drop=True).drop(columns="n_base")
    pd.testing.assert_frame_equal(row, prefix, check_exact=True)
    # and the bootstrap intervals shrink with N
    conf = table.pivot(index="n_base", columns="input", values="ST_conf")
    assert np.all(conf.loc[n_base] < conf.loc[2**6])


def test_convergence_table_with_second_order_design(ishigami_problem):
    X = sample(ishigami_problem, 2**7, seed=8, second_order=True)
    table = convergence_table(
        ishigami_problem, Ishigami.evaluate(X), 2**7, second_order=True, min_k=5, n_resamples=50
    )
    assert sorted(set(table["n_base"])) == [32, 64, 128]


def test_convergence_table_rejects_inconsistent_arguments(ishigami_problem, ishigami_run):
    n_base, Y = ishigami_run
    with pytest.raises(ValueError, match="Y must hold"):
        convergence_table(ishigami_problem, Y[:-5], n_base)
    with pytest.raises(ValueError, match="Y must hold"):
        convergence_table(ishigami_problem, Y, n_base // 2)
    with pytest.raises(ValueError, match="min_k"):
        convergence_table(ishigami_problem, Y, n_base, min_k=13)
    with pytest.raises(ValueError, match="n_base"):
        convergence_table(ishigami_problem, Y, 3000)


def test_groups_give_one_row_per_group():
    n_base = 2**11
    X = sample(GROUPED, n_base, seed=21)
    assert X.shape == (n_base * (3 + 2), 4)  # D counts groups, not inputs
    table = analyze(GROUPED, Ishigami.evaluate(X[:, :3]), n_resamples=100)
    assert table["input"].tolist() == ["g1", "g2", "g3"]
    # the dummy input adds nothing to group g3 = {x3, dummy}
    np.testing.assert_allclose(table["S1"], ISHIGAMI_S1, atol=0.03)
    np.testing.assert_allclose(table["ST"], ISHIGAMI_ST, atol=0.03)


@pytest.mark.parametrize("n_base", [0, 3, 100, -4, 2.0, True, "8"])
def test_n_base_must_be_a_power_of_two(ishigami_problem, n_base):
    with pytest.raises(ValueError, match="n_base"):
        sample(ishigami_problem, n_base, seed=1)


def test_all_supported_distributions_are_sampled_as_specified():
    problem = make_problem(
        ["u", "n", "tn", "ln", "tri"],
        bounds=[[2.0, 4.0], [10.0, 0.5], [-1.0, 1.0, 0.0, 2.0], [0.0, 0.25], [1.0, 3.0, 0.25]],
        dists=["unif", "norm", "truncnorm", "lognorm", "triang"],
    )
    X = sample(problem, 2**12, seed=17)
    A = X[:: 5 + 2]  # the A matrix: plain draws of every input
    u, n, tn, ln, tri = A.T
    assert u.min() >= 2.0 and u.max() <= 4.0
    assert np.mean(u) == pytest.approx(3.0, abs=0.01)
    assert np.mean(n) == pytest.approx(10.0, abs=0.02)
    assert np.std(n) == pytest.approx(0.5, rel=0.02)
    assert tn.min() >= -1.0 and tn.max() <= 1.0
    assert np.mean(np.log(ln)) == pytest.approx(0.0, abs=0.01)
    assert np.std(np.log(ln)) == pytest.approx(0.25, rel=0.02)
    assert tri.min() >= 1.0 and tri.max() <= 3.0
    # peak at 1 + 0.25 * 2 = 1.5: mean of a triangle is (start + end + mode) / 3
    assert np.mean(tri) == pytest.approx((1.0 + 3.0 + 1.5) / 3.0, abs=0.01)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"names": []}, "names"),
        ({"names": "abc"}, "names"),
        ({"names": ["a", "a"]}, "unique"),
        ({"names": ["a", "b"], "bounds": [[0, 1]]}, "bounds"),
        ({"names": ["a"], "bounds": [[1, 0]]}, "lower < upper"),
        ({"names": ["a"], "bounds": [[0, np.inf]]}, "finite"),
        ({"names": ["a"], "dists": ["gauss"]}, "dists"),
        ({"names": ["a"], "dists": ["norm"]}, "bounds are required"),
        ({"names": ["a"], "bounds": [[0.0, -1.0]], "dists": ["norm"]}, "std > 0"),
        ({"names": ["a"], "bounds": [[0.0, 1.0]], "dists": ["truncnorm"]}, "4 finite numbers"),
        ({"names": ["a"], "bounds": [[0.0, 1.0, 1.5]], "dists": ["triang"]}, "peak"),
        ({"names": ["a", "b"], "groups": ["g"]}, "groups"),
        ({"names": ["a", "b"], "groups": ["g", "g"]}, "two distinct groups"),
    ],
)
def test_make_problem_rejects_bad_definitions(kwargs, message):
    with pytest.raises(ValueError, match=message):
        make_problem(**kwargs)


def test_analyze_rejects_bad_outputs(ishigami_problem):
    with pytest.raises(ValueError, match="multiple of 5"):
        analyze(ishigami_problem, np.arange(12.0))
    Y = np.arange(40.0)
    Y[3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        analyze(ishigami_problem, Y)
    with pytest.raises(ValueError, match="constant"):
        analyze(ishigami_problem, np.ones(40))
    with pytest.raises(ValueError, match="conf_level"):
        analyze(ishigami_problem, np.arange(40.0), conf_level=1.5)
    with pytest.raises(ValueError, match="seed"):
        analyze(ishigami_problem, np.arange(40.0), seed=-1)


def test_linear_variance_contribution_by_hand():
    pct = linear_variance_contribution([1.0, -2.0, 0.0], [3.0, 1.0, 5.0])
    np.testing.assert_allclose(pct, [900.0 / 13.0, 400.0 / 13.0, 0.0])
    assert pct.sum() == pytest.approx(100.0)


@pytest.mark.parametrize(
    "sensitivity, std, message",
    [
        ([1.0, 2.0], [1.0], "shape"),
        ([1.0, 2.0], [1.0, -1.0], "non-negative"),
        ([0.0, 0.0], [1.0, 1.0], "zero"),
        ([np.nan], [1.0], "sensitivity"),
    ],
)
def test_linear_variance_contribution_rejects_bad_input(sensitivity, std, message):
    with pytest.raises(ValueError, match=message):
        linear_variance_contribution(sensitivity, std)


def test_linear_budget_agrees_with_sobol_on_a_linear_model():
    slopes = np.array([2.0, 1.0, 0.5])
    sigmas = np.array([1.0, 1.5, 2.0])
    problem = make_problem(
        ["a", "b", "c"], bounds=[[0.0, s] for s in sigmas], dists=["norm"] * 3
    )
    X = sample(problem, 2**11, seed=31)
    table = analyze(problem, X @ slopes, n_resamples=100)
    linear = linear_variance_contribution(slopes, sigmas)
    np.testing.assert_allclose(linear, 100.0 * np.array([4.0, 2.25, 1.0]) / 7.25)
    np.testing.assert_allclose(100.0 * table["ST"] / table["ST"].sum(), linear, atol=2.0)
    assert not flag_disagreement(linear, table["ST"]).any()


def test_linearisation_missing_curvature_is_flagged():
    # y = a + b**2 at the nominal point (0, 0): the local slope of b is zero,
    # yet b carries two thirds of the variance (Var a = 1, Var b**2 = 2).
    problem = make_problem(["a", "b"], bounds=[[0.0, 1.0], [0.0, 1.0]], dists=["norm"] * 2)
    X = sample(problem, 2**11, seed=32)
    table = analyze(problem, X[:, 0] + X[:, 1] ** 2, n_resamples=100)
    np.testing.assert_allclose(table["ST"], [1.0 / 3.0, 2.0 / 3.0], atol=0.05)
    linear = linear_variance_contribution([1.0, 0.0], [1.0, 1.0])
    np.testing.assert_array_equal(flag_disagreement(linear, table["ST"]), [True, True])


def test_flag_disagreement_rule():
    # Sobol' shares of [0.45, 0.45, 0.1, -0.01] (negative clipped): 45, 45, 10, 0
    linear = [50.0, 30.0, 20.0, 0.0]
    sobol_total = [0.45, 0.45, 0.10, -0.01]
    # 20 against 10: twice and 10 points apart (relative rule); 50 against 45: neither
    np.testing.assert_array_equal(flag_disagreement(linear, sobol_total), [False, True, True, False])
    np.testing.assert_array_equal(
        flag_disagreement(linear, sobol_total, ratio=2.5), [False, True, False, False]
    )
    np.testing.assert_array_equal(
        flag_disagreement(linear, sobol_total, threshold=4.0), [True, True, True, False]
    )
    # the issue's case: cam_bore_clearance on te_p2p, linear 0.03 %, Sobol' 7.5 %
    assert flag_disagreement([0.03, 99.97], [0.075, 0.925]).tolist() == [True, False]
    # negligible inputs: three times the other but under 3 points apart
    assert not flag_disagreement([0.1, 99.9], [0.003, 0.997]).any()
    with pytest.raises(ValueError, match="ratio"):
        flag_disagreement(linear, sobol_total, ratio=0.5)
    with pytest.raises(ValueError, match="sobol_total"):
        flag_disagreement(linear, [0.1, 0.2])
    with pytest.raises(ValueError, match="threshold"):
        flag_disagreement(linear, sobol_total, threshold=-1.0)
