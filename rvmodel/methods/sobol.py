"""Variance-based (Sobol') sensitivity indices, through SALib.

A thin, strict layer over ``SALib.sample.sobol.sample`` and
``SALib.analyze.sobol.analyze``: it validates the problem, always seeds both
the scrambled Sobol' design and the bootstrap, returns tidy pandas frames, and
recomputes the indices on nested prefixes of one design to show convergence.

Design layout (SALib 1.6, ``SALib/sample/sobol.py``).  From ``N`` points of a
scrambled Sobol' sequence in ``2D`` dimensions, split into matrices ``A`` and
``B``, the design is written base point by base point: for each ``i`` the
block ``A_i, AB_i^(1..D), [BA_i^(1..D)], B_i`` of ``D + 2`` rows (``2D + 2``
with second order), where ``D`` counts inputs, or groups if groups are
defined.  A scrambled Sobol' generator with a given seed yields the same
first ``n`` points whatever the total requested, so the first ``2**k``
blocks of a design of base size ``N`` are exactly the design of base size
``2**k``; :func:`convergence_table` relies on this (and the tests check it).

References
----------
Saltelli, A., Annoni, P., Azzini, I., Campolongo, F., Ratto, M., Tarantola,
S. (2010). Variance based sensitivity analysis of model output. Design and
estimator for the total sensitivity index. Computer Physics Communications
181(2), 259-270 (first- and total-order estimators).
Saltelli, A. (2002). Making best use of model evaluations to compute
sensitivity indices. Computer Physics Communications 145(2), 280-297
(second order).
Herman, J., Usher, W. (2017). SALib: an open-source Python library for
sensitivity analysis. Journal of Open Source Software 2(9), 97.
"""

from __future__ import annotations

import copy
import numbers
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

__all__ = [
    "DISTRIBUTIONS",
    "analyze",
    "convergence_table",
    "flag_disagreement",
    "linear_variance_contribution",
    "make_problem",
    "sample",
]

#: Distributions understood by SALib, with the meaning of their ``bounds``.
DISTRIBUTIONS = {
    "unif": "[lower, upper]",
    "norm": "[mean, std]",
    "truncnorm": "[lower, upper, mean, std]",
    "lognorm": "[mean, std] of ln(x)",
    "triang": "[start, end, peak as fraction of end - start]",
}

def make_problem(names, bounds=None, dists=None, groups=None) -> dict:
    """Build and validate a SALib problem definition.

    Parameters
    ----------
    names : sequence of str
        Unique input names, e.g. tolerance names.
    bounds : sequence of sequences of float, optional
        One entry per input, whose meaning depends on its distribution (see
        :data:`DISTRIBUTIONS`).  Defaults to ``[0, 1]`` for every input,
        which requires uniform distributions.
    dists : sequence of str, optional
        One of ``'unif'``, ``'norm'``, ``'truncnorm'``, ``'lognorm'``,
        ``'triang'`` per input; default all uniform.  SALib additionally
        requires a non-negative ``end`` for ``'triang'``.
    groups : sequence of str, optional
        Group name per input.  Inputs sharing a group are resampled together,
        and the indices are reported once per group.  At least two distinct
        groups are needed (one group would have S1 = ST = 1 trivially, and
        SALib then silently ignores the grouping when sampling).

    Returns
    -------
    dict
        ``{'num_vars', 'names', 'bounds'[, 'dists'][, 'groups']}``.

    Reference: Herman & Usher (2017), J. Open Source Softw. 2(9), 97.

    Examples
    --------
    >>> p = make_problem(["e_um", "r_mm"], bounds=[[0, 10], [4.0, 0.1]],
    ...                  dists=["unif", "norm"])
    >>> p["num_vars"], p["dists"]
    (2, ['unif', 'norm'])
    """
    if isinstance(names, str) or not isinstance(names, Sequence) or len(names) == 0:
        raise ValueError(f"names must be a non-empty sequence of str, got {names!r}")
    names = list(names)
    if not all(isinstance(n, str) and n for n in names):
        raise ValueError(f"names must all be non-empty strings, got {names!r}")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"names must be unique; repeated: {duplicates}")
    n_inputs = len(names)

    if dists is not None:
        if isinstance(dists, str) or len(dists) != n_inputs:
            raise ValueError(f"dists must be a sequence of {n_inputs} distribution names, got {dists!r}")
        dists = list(dists)
        unknown = [d for d in dists if d not in DISTRIBUTIONS]
        if unknown:
            raise ValueError(f"dists must be among {sorted(DISTRIBUTIONS)}; unknown: {unknown}")

    if bounds is None:
        if dists is not None and any(d != "unif" for d in dists):
            raise ValueError("bounds are required for non-uniform dists (see DISTRIBUTIONS)")
        bounds = [[0.0, 1.0] for _ in names]
    if isinstance(bounds, str) or len(bounds) != n_inputs:
        raise ValueError(f"bounds must have one entry per input ({n_inputs}), got {bounds!r}")
    bounds = [
        _checked_bounds(name, b, "unif" if dists is None else d)
        for name, b, d in zip(names, bounds, dists or [None] * n_inputs)
    ]

    problem = {"num_vars": n_inputs, "names": names, "bounds": bounds}
    if dists is not None:
        problem["dists"] = dists
    if groups is not None:
        if isinstance(groups, str) or len(groups) != n_inputs:
            raise ValueError(f"groups must give one group name per input ({n_inputs}), got {groups!r}")
        groups = list(groups)
        if not all(isinstance(g, str) and g for g in groups):
            raise ValueError(f"groups must all be non-empty strings, got {groups!r}")
        if len(set(groups)) < 2:
            raise ValueError("groups must define at least two distinct groups")
        problem["groups"] = groups
    return problem


def sample(problem: Mapping, n_base: int, seed: int, second_order: bool = False) -> np.ndarray:
    """Saltelli design on a scrambled, seeded Sobol' sequence.

    Parameters
    ----------
    problem : dict
        From :func:`make_problem`.
    n_base : int
        Base sample size ``N``; a power of two, which keeps the balance
        properties of the Sobol' sequence and makes nested prefixes usable by
        :func:`convergence_table`.
    seed : int
        Seed of the scrambling; the same seed gives the same design.
    second_order : bool
        Also build the ``BA`` matrices needed for second-order indices.

    Returns
    -------
    ndarray, shape (N * (D + 2), num_vars) or (N * (2D + 2), num_vars)
        Model inputs, one row per model evaluation, ``D`` being the number of
        inputs or of groups.

    Reference: Saltelli et al. (2010), Comput. Phys. Commun. 181, 259-270.

    Examples
    --------
    >>> p = make_problem(["a", "b", "c"])
    >>> sample(p, 8, seed=1).shape          # 8 * (3 + 2) rows
    (40, 3)
    """
    problem = _validated_problem(problem)
    _check_power_of_two(n_base, "n_base")
    seed = _checked_seed(seed)
    from SALib.sample import sobol as _salib_sample  # here: SALib imports scipy.stats, most of a second

    # SALib's scale_samples marks the problem dict as scaled: work on a copy.
    return _salib_sample.sample(
        copy.deepcopy(problem),
        n_base,
        calc_second_order=bool(second_order),
        scramble=True,
        seed=seed,
    )


def analyze(
    problem: Mapping,
    Y,
    second_order: bool = False,
    n_resamples: int = 1000,
    conf_level: float = 0.95,
    seed: int = 0,
):
    """First- and total-order Sobol' indices with bootstrap confidence intervals.

    Parameters
    ----------
    problem : dict
        The problem the design was built from.
    Y : array_like, shape (n_rows,)
        Model outputs in the row order of :func:`sample`.
    second_order : bool
        Must match the design; also returns second-order indices.
    n_resamples : int
        Bootstrap resamples for the confidence intervals.
    conf_level : float
        Confidence level of the ``*_conf`` half-widths (normal approximation
        of the bootstrap distribution).
    seed : int
        Seed of the bootstrap, so that the same inputs give identical numbers.

    Returns
    -------
    indices : DataFrame
        One row per input (or group): ``input, S1, S1_conf, ST, ST_conf``.
    second : DataFrame, only when ``second_order``
        One row per pair: ``input_1, input_2, S2, S2_conf``.  The function
        then returns the tuple ``(indices, second)``.

    Reference: Saltelli et al. (2010), Comput. Phys. Commun. 181, 259-270
    (S1, ST); Saltelli (2002), Comput. Phys. Commun. 145, 280-297 (S2).

    Examples
    --------
    >>> p = make_problem(["a", "b"])
    >>> X = sample(p, 256, seed=3)
    >>> table = analyze(p, X[:, 0] + 0.1 * X[:, 1], n_resamples=100)
    >>> table["input"].tolist(), bool(table["ST"].iloc[0] > 0.9)
    (['a', 'b'], True)
    """
    problem = _validated_problem(problem)
    Y = _checked_outputs(Y, _rows_per_base_point(problem, second_order))
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, numbers.Integral) or n_resamples < 2:
        raise ValueError(f"n_resamples must be an integer >= 2, got {n_resamples!r}")
    if not 0.0 < conf_level < 1.0:
        raise ValueError(f"conf_level must lie strictly between 0 and 1, got {conf_level!r}")
    seed = _checked_seed(seed)

    from SALib.analyze import sobol as _salib_analyze  # here, as in sample()

    # SALib only seeds when `seed` is truthy (seed=0 would fall back to the
    # global NumPy state), so hand it a Generator, which is always truthy.
    result = _salib_analyze.analyze(
        copy.deepcopy(problem),
        Y,
        calc_second_order=bool(second_order),
        num_resamples=int(n_resamples),
        conf_level=float(conf_level),
        seed=np.random.default_rng(seed),
    )
    labels = _factor_labels(problem)
    indices = pd.DataFrame(
        {
            "input": labels,
            "S1": result["S1"],
            "S1_conf": result["S1_conf"],
            "ST": result["ST"],
            "ST_conf": result["ST_conf"],
        }
    )
    if not second_order:
        return indices
    pairs = [(j, k) for j in range(len(labels)) for k in range(j + 1, len(labels))]
    second = pd.DataFrame(
        {
            "input_1": [labels[j] for j, _ in pairs],
            "input_2": [labels[k] for _, k in pairs],
            "S2": [result["S2"][j, k] for j, k in pairs],
            "S2_conf": [result["S2_conf"][j, k] for j, k in pairs],
        }
    )
    return indices, second


def convergence_table(
    problem: Mapping,
    Y,
    n_base: int,
    second_order: bool = False,
    min_k: int = 6,
    n_resamples: int = 1000,
    conf_level: float = 0.95,
    seed: int = 0,
) -> pd.DataFrame:
    """First- and total-order indices on nested prefixes of one Saltelli design.

    For ``k = min_k, ..., log2(n_base)`` the indices are recomputed from the
    first ``2**k`` base points, i.e. the first ``2**k * (D + 2)`` rows of
    ``Y`` (``2**k * (2D + 2)`` with second order).  That prefix is exactly
    the design :func:`sample` builds for base size ``2**k`` with the same
    seed, so no model evaluation is wasted and the last rows equal
    :func:`analyze` on the full ``Y``.

    Parameters
    ----------
    problem : dict
        The problem the design was built from.
    Y : array_like
        Outputs of the full design of base size ``n_base``.
    n_base : int
        Base size of the full design (a power of two).
    second_order : bool
        Whether the design includes the ``BA`` blocks (only first and total
        order are tabulated).
    min_k : int
        Smallest prefix is ``2**min_k`` base points.
    n_resamples, conf_level, seed
        As in :func:`analyze`; the same bootstrap seed is used for every N.

    Returns
    -------
    DataFrame
        ``n_base, input, S1, S1_conf, ST, ST_conf``, one row per N and input.

    Reference: Saltelli et al. (2010), Comput. Phys. Commun. 181, 259-270.

    Examples
    --------
    >>> p = make_problem(["a", "b"])
    >>> X = sample(p, 64, seed=3)
    >>> t = convergence_table(p, X[:, 0] + X[:, 1] ** 2, 64, min_k=4, n_resamples=50)
    >>> sorted(set(t["n_base"]))
    [16, 32, 64]
    """
    problem = _validated_problem(problem)
    _check_power_of_two(n_base, "n_base")
    step = _rows_per_base_point(problem, second_order)
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 1 or Y.size != n_base * step:
        raise ValueError(
            f"Y must hold n_base * {step} = {n_base * step} outputs for this design, "
            f"got shape {Y.shape}"
        )
    k_max = int(n_base).bit_length() - 1
    if isinstance(min_k, bool) or not isinstance(min_k, numbers.Integral) or not 1 <= min_k <= k_max:
        raise ValueError(f"min_k must be an integer in [1, log2(n_base) = {k_max}], got {min_k!r}")

    frames = []
    for k in range(int(min_k), k_max + 1):
        n = 2**k
        indices = analyze(
            problem,
            Y[: n * step],
            second_order=second_order,
            n_resamples=n_resamples,
            conf_level=conf_level,
            seed=seed,
        )
        if second_order:
            indices = indices[0]
        indices.insert(0, "n_base", n)
        frames.append(indices)
    return pd.concat(frames, ignore_index=True)


def linear_variance_contribution(sensitivity, std) -> np.ndarray:
    """Percentage contribution of each input to the variance of a linearised model.

    With ``y ~ y0 + sum_i S_i (x_i - x_i0)`` and independent inputs of
    standard deviation ``sigma_i``, ``Var y = sum_i (S_i sigma_i)**2``, so input
    ``i`` contributes ``100 (S_i sigma_i)**2 / sum_j (S_j sigma_j)**2`` percent.
    For such a model this share equals the (normalised) Sobol' index, which is
    what :func:`flag_disagreement` compares against.

    Parameters
    ----------
    sensitivity : array_like, shape (n,)
        Local sensitivities ``dy/dx_i`` (e.g. from the five-point stencil).
    std : array_like, shape (n,)
        Standard deviations of the inputs (non-negative).

    Returns
    -------
    ndarray, shape (n,)
        Percentages summing to 100.

    Reference: Taylor, J. R. (1997). An Introduction to Error Analysis,
    2nd ed., section 3.11 (propagation of independent errors).

    Examples
    --------
    >>> linear_variance_contribution([1.0, 2.0], [3.0, 1.0]).round(2).tolist()
    [69.23, 30.77]
    """
    sensitivity = _finite_vector(sensitivity, "sensitivity")
    std = _finite_vector(std, "std")
    if std.shape != sensitivity.shape:
        raise ValueError(f"std must have the shape of sensitivity {sensitivity.shape}, got {std.shape}")
    if np.any(std < 0.0):
        raise ValueError("std must be non-negative")
    variance_terms = (sensitivity * std) ** 2
    total = variance_terms.sum()
    if total == 0.0:
        raise ValueError("sensitivity * std is zero for every input: the linear variance is zero")
    return 100.0 * variance_terms / total


def flag_disagreement(linear_pct, sobol_total, threshold: float = 10.0, ratio: float = 2.0,
                      min_points: float = 3.0) -> np.ndarray:
    """Flag inputs on which the linear (RSS) budget and the Sobol' indices disagree.

    Rule: the Sobol' total indices are turned into shares of 100 %,
    ``100 ST_i / sum_j ST_j`` (negative Monte Carlo estimates clipped to
    zero first), and input ``i`` is flagged when its linear share and its
    Sobol' share

    * differ by more than ``threshold`` percentage points (absolute), or
    * one is at least ``ratio`` times the other and they differ by at least
      ``min_points`` points (relative: 0.03 % against 7.5 % is flagged,
      though 7.5 points is under the absolute threshold; 0.1 % against
      0.3 % is not, being noise among negligible inputs).

    Shares rather than ranks are compared because ranks among the many
    negligible inputs are reshuffled by Monte Carlo noise, while a shift of
    10 points in share, or a share that is several points and doubles,
    always matters.  Disagreement means that the linearisation misses
    interactions or curvature (e.g. a tolerance whose local slope is zero at
    nominal but which acts quadratically), so the RSS budget should not be
    trusted for that input.

    Parameters
    ----------
    linear_pct : array_like, shape (n,)
        From :func:`linear_variance_contribution` (percent).
    sobol_total : array_like, shape (n,)
        Total-order Sobol' indices ``ST`` of the same inputs, same order.
    threshold : float
        Allowed absolute difference of shares, in percentage points.
    ratio, min_points : float
        The relative rule: a factor ``>= ratio`` between the shares and a
        difference ``>= min_points`` percentage points.

    Returns
    -------
    ndarray of bool, shape (n,)

    Reference: Saltelli, A. et al. (2008). Global Sensitivity Analysis: The
    Primer. Wiley, chapter 1 (limits of derivative-based measures).

    Examples
    --------
    >>> flag_disagreement([70.0, 30.0, 0.0], [0.62, 0.25, 0.13]).tolist()
    [False, False, True]
    >>> flag_disagreement([99.97, 0.03], [0.925, 0.075]).tolist()   # 0.03 % against 7.5 %
    [False, True]
    """
    linear_pct = _finite_vector(linear_pct, "linear_pct")
    sobol_total = _finite_vector(sobol_total, "sobol_total")
    if sobol_total.shape != linear_pct.shape:
        raise ValueError(
            f"sobol_total must have the shape of linear_pct {linear_pct.shape}, got {sobol_total.shape}"
        )
    if not np.isfinite(threshold) or threshold < 0.0:
        raise ValueError(f"threshold must be a non-negative number of percentage points, got {threshold!r}")
    if not np.isfinite(ratio) or ratio < 1.0:
        raise ValueError(f"ratio must be a number >= 1, got {ratio!r}")
    if not np.isfinite(min_points) or min_points < 0.0:
        raise ValueError(f"min_points must be a non-negative number of percentage points, got {min_points!r}")
    clipped = np.clip(sobol_total, 0.0, None)
    if clipped.sum() == 0.0:
        raise ValueError("sobol_total must have a positive sum")
    sobol_pct = 100.0 * clipped / clipped.sum()
    difference = np.abs(linear_pct - sobol_pct)
    relative = (np.maximum(linear_pct, sobol_pct) >= ratio * np.minimum(linear_pct, sobol_pct)) \
        & (difference >= min_points)
    return (difference > threshold) | relative


# --- validation helpers -------------------------------------------------


def _checked_bounds(name: str, b, dist: str) -> list[float]:
    expected = {"unif": 2, "norm": 2, "truncnorm": 4, "lognorm": 2, "triang": 3}[dist]
    try:
        values = [float(v) for v in b]
    except (TypeError, ValueError):
        raise ValueError(f"bounds for {name!r} must be numbers, got {b!r}") from None
    if len(values) != expected or not np.all(np.isfinite(values)):
        raise ValueError(
            f"bounds for {name!r} ({dist}) must be {expected} finite numbers "
            f"{DISTRIBUTIONS[dist]}, got {b!r}"
        )
    if dist == "unif" and not values[0] < values[1]:
        raise ValueError(f"bounds for {name!r} (unif) need lower < upper, got {b!r}")
    if dist in ("norm", "lognorm") and not values[1] > 0.0:
        raise ValueError(f"bounds for {name!r} ({dist}) need std > 0, got {b!r}")
    if dist == "truncnorm" and not (values[0] < values[1] and values[3] > 0.0):
        raise ValueError(f"bounds for {name!r} (truncnorm) need lower < upper and std > 0, got {b!r}")
    if dist == "triang" and not (values[0] < values[1] and values[1] >= 0.0 and 0.0 <= values[2] < 1.0):
        raise ValueError(
            f"bounds for {name!r} (triang) need start < end, end >= 0 and peak in [0, 1), got {b!r}"
        )
    return values


def _validated_problem(problem: Mapping) -> dict:
    if not isinstance(problem, Mapping) or "names" not in problem:
        raise ValueError("problem must be a dict as returned by make_problem")
    validated = make_problem(
        problem["names"], problem.get("bounds"), problem.get("dists"), problem.get("groups")
    )
    if problem.get("num_vars", validated["num_vars"]) != validated["num_vars"]:
        raise ValueError("problem['num_vars'] does not match the number of names")
    return validated


def _factor_labels(problem: dict) -> list[str]:
    """Inputs, or groups in order of first appearance (SALib's convention)."""
    if "groups" not in problem:
        return list(problem["names"])
    return list(dict.fromkeys(problem["groups"]))


def _rows_per_base_point(problem: dict, second_order: bool) -> int:
    n_factors = len(_factor_labels(problem))
    return 2 * n_factors + 2 if second_order else n_factors + 2


def _checked_outputs(Y, step: int) -> np.ndarray:
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 1 or Y.size == 0 or Y.size % step:
        raise ValueError(
            f"Y must be a 1-D array whose length is a multiple of {step} "
            f"(rows per base point of this design), got shape {Y.shape}"
        )
    n_bad = int(np.count_nonzero(~np.isfinite(Y)))
    if n_bad:
        raise ValueError(f"Y contains {n_bad} non-finite outputs; failed model runs must be handled first")
    if np.ptp(Y) == 0.0:
        raise ValueError("Y is constant: the variance to decompose is zero")
    return Y


def _check_power_of_two(n, name: str) -> None:
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 1 or (n & (n - 1)):
        raise ValueError(f"{name} must be a power of two (1, 2, 4, ...), got {n!r}")


def _checked_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _finite_vector(values, name: str) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError(f"{name} must be a non-empty 1-D array of finite numbers, got {values!r}")
    return values
