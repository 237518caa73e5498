"""Polynomial-chaos surrogates: least-squares fit, validation, and Sobol' indices from the coefficients.

A polynomial chaos expansion (PCE) of a model ``y = f(x)`` whose inputs are
independent, ``x_i`` with marginal ``F_i``, is

    y ~ sum_a c_a Psi_a(x),    Psi_a(x) = prod_i psi_(a_i)^(i)(x_i),

with ``psi_k^(i)`` the polynomial of degree ``k`` orthonormal under ``F_i``
(Legendre for a uniform, Hermite for a normal, built by the Stieltjes
procedure for a truncated normal) and ``a`` running over the multi-indices
of a hyperbolic truncation: ``(sum_i a_i**q)**(1/q) <= p`` for total degree
``p`` and q-norm ``0 < q <= 1`` (``q = 1``: all terms of total degree ``<= p``;
smaller ``q`` drops high-order interactions first).  OpenTURNS supplies the
orthonormal families (``OrthogonalProductPolynomialFactory``) and the
truncation (``HyperbolicAnisotropicEnumerateFunction``); this module fits the
coefficients by ordinary least squares on a design of model runs and chooses
the basis by the leave-one-out error, which least squares gives in closed
form, ``e_i / (1 - h_ii)`` with ``h`` the diagonal of the hat matrix.

The basis (:func:`select_chaos`) is screened: inputs whose total index in a
first, low-degree fit is small keep their main effect only, which frees the
runs for the high-degree interactions of the others.  A max over peaks (max |TE|,
peak-to-peak TE) has kinks where the peak that sets it changes; a small error
type then acts mostly through interactions with the large ones (its first-order
index near zero, its total index not), and a truncation that drops those
interactions (q-norm below 1, or a degree too low) drops its total index with
them.

Sobol' indices are read off the coefficients (Sudret 2008): with
``D = sum_(a != 0) c_a**2`` the variance, the first-order index of a group
of inputs ``G`` (one error type's per-element inputs, say) sums ``c_a**2``
over the terms that involve inputs of ``G`` only, the total index over the
terms that involve any input of ``G``, each divided by ``D``.  Their
interval comes from the bootstrap of the fit: the design's rows resampled
with replacement, the same basis refitted, the percentile interval of the
indices.

Validation on runs the fit did not see: ``Q2 = 1 - sum (y - y_hat)**2 /
sum (y - mean y)**2`` and the largest absolute error.

References
----------
Sudret, B. (2008). Global sensitivity analysis using polynomial chaos
expansions. Reliability Engineering & System Safety 93(7), 964-979.
Blatman, G., Sudret, B. (2011). Adaptive sparse polynomial chaos expansion
based on least angle regression. J. Comput. Phys. 230(6), 2345-2367
(hyperbolic truncation, leave-one-out error).
Baudin, M., Dutfoy, A., Iooss, B., Popelin, A.-L. (2017). OpenTURNS: an
industrial software for uncertainty quantification in simulation. In
Handbook of Uncertainty Quantification, Springer, 2001-2038.

Example
-------
>>> import openturns as ot
>>> marginals = [ot.Uniform(-1.0, 1.0), ot.Normal(0.0, 2.0)]
>>> x = np.column_stack([np.linspace(-1, 1, 50), np.tile([-2.0, 0.0, 2.0, 1.0, -1.0], 10)])
>>> chaos = fit_chaos(x, 3.0 + x[:, 0] + 0.5 * x[:, 1] ** 2, marginals, degree=2)
>>> round(float(evaluate_chaos(chaos, np.array([[0.5, 2.0]]))[0]), 6)
5.5
>>> s1, st = chaos_sobol(chaos, [[0], [1]])
>>> np.round(st, 3).tolist()    # Var = 1/3 (x0) + 0.25 Var(x1**2) = 8 (x1)
[0.04, 0.96]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Chaos", "chaos_gradient", "chaos_sobol", "bootstrap_sobol", "evaluate_chaos", "fit_chaos",
           "pick_freeze_sobol", "select_chaos", "univariate_bases", "validate"]


@dataclass(frozen=True)
class Chaos:
    """A fitted polynomial chaos expansion.

    Attributes
    ----------
    multi_indices : ndarray of int, shape (P, d)
        Degree of each input in each term (row 0 is the constant).
    coefficients : ndarray, shape (P,)
    bases : tuple of ndarray
        Per input, the monomial coefficients of its orthonormal polynomials,
        shape (degree + 1, degree + 1), row k the polynomial of degree k.
    degree, q_norm : the truncation.
    loo_q2 : float
        ``1 - (leave-one-out mean squared error) / Var y`` of the fit.
    """

    multi_indices: np.ndarray
    coefficients: np.ndarray
    bases: tuple
    degree: int
    q_norm: float
    loo_q2: float

    @property
    def mean(self) -> float:
        return float(self.coefficients[0])

    @property
    def variance(self) -> float:
        return float(np.sum(self.coefficients[1:] ** 2))


def univariate_bases(marginals, degree: int) -> tuple:
    """Monomial coefficients of the polynomials orthonormal under each OpenTURNS marginal,
    degrees 0..``degree`` (:class:`Chaos` ``bases``)."""
    import openturns as ot
    families = ot.OrthogonalProductPolynomialFactory(list(marginals)).getPolynomialFamilyCollection()
    bases = []
    for family in families:
        table = np.zeros((degree + 1, degree + 1))
        for k in range(degree + 1):
            coefficients = np.asarray(family.build(k).getCoefficients(), dtype=float)
            table[k, :coefficients.size] = coefficients
        bases.append(table)
    return tuple(bases)


def _multi_indices(dimension: int, degree: int, q_norm: float) -> np.ndarray:
    """The multi-indices of the hyperbolic truncation, in OpenTURNS' order (constant first)."""
    import openturns as ot
    enumerate_function = ot.HyperbolicAnisotropicEnumerateFunction(dimension, q_norm)
    size = enumerate_function.getBasisSizeFromTotalDegree(degree)
    return np.array([list(enumerate_function(k)) for k in range(size)], dtype=np.int64).reshape(size, dimension)


def _design_matrix(multi_indices: np.ndarray, bases: tuple, x: np.ndarray) -> np.ndarray:
    """Psi_a(x) for every row of x and term a: shape (n, P)."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != multi_indices.shape[1]:
        raise ValueError(f"x must have shape (n, {multi_indices.shape[1]}), got {x.shape}")
    matrix = np.ones((x.shape[0], multi_indices.shape[0]))
    for i, table in enumerate(bases):
        used = multi_indices[:, i]
        terms = np.flatnonzero(used)
        if not terms.size:
            continue
        # values of psi_0..psi_p at x_i, Horner on each polynomial: shape (n, p + 1);
        # only the terms in which x_i appears (psi_0 = 1 elsewhere)
        values = np.polynomial.polynomial.polyval(x[:, i], table[: used.max() + 1].T).T
        matrix[:, terms] *= values[:, used[terms]]
    return matrix


def _least_squares(matrix: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, float]:
    """Coefficients and the leave-one-out Q2 (closed form through the hat matrix)."""
    q, r = np.linalg.qr(matrix)
    coefficients = np.linalg.solve(r, q.T @ y)
    leverage = np.sum(q * q, axis=1)
    residuals = y - matrix @ coefficients
    loo = residuals / np.clip(1.0 - leverage, 1e-12, None)
    return coefficients, float(1.0 - np.mean(loo**2) / np.var(y))


def _checked(x, y, marginals) -> tuple[np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.ndim != 2 or y.shape != (x.shape[0],) or x.shape[1] != len(marginals):
        raise ValueError(f"x must be (n, {len(marginals)}) and y (n,), got {x.shape} and {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite (failed model runs must be handled first)")
    if np.ptp(y) == 0.0:
        raise ValueError("y is constant: nothing to expand")
    return x, y


def fit_chaos(x, y, marginals, degree: int, q_norm: float = 1.0) -> Chaos:
    """Least-squares PCE of total degree ``degree`` and q-norm ``q_norm`` on the design ``(x, y)``.

    ``marginals`` are the inputs' OpenTURNS distributions (``ot.Uniform``,
    ``ot.Normal``, ``ot.TruncatedNormal``...), one per column of ``x``.

    Reference: Blatman & Sudret (2011), J. Comput. Phys. 230, 2345-2367.
    """
    x, y = _checked(x, y, marginals)
    multi_indices = _multi_indices(x.shape[1], degree, q_norm)
    if multi_indices.shape[0] > x.shape[0]:
        raise ValueError(f"degree {degree}: {multi_indices.shape[0]} terms for {x.shape[0]} runs; "
                         "lower the degree or q_norm, or give more runs")
    return _fit_indices(x, y, marginals, multi_indices, degree, q_norm)


def _screened_indices(dimension: int, degree: int, q_norm: float, interacting) -> np.ndarray:
    """The hyperbolic truncation in the ``interacting`` inputs, and the main effects (degrees
    1..``degree``, no interactions) of the others, constant first."""
    interacting = list(interacting)
    inner = _multi_indices(len(interacting), degree, q_norm) if interacting else np.zeros((1, 0), dtype=np.int64)
    full = np.zeros((inner.shape[0], dimension), dtype=np.int64)
    full[:, interacting] = inner
    additive = [i for i in range(dimension) if i not in interacting]
    main = np.zeros((len(additive) * degree, dimension), dtype=np.int64)
    for k, i in enumerate(additive):
        main[k * degree:(k + 1) * degree, i] = np.arange(1, degree + 1)
    return np.vstack([full, main])


def _fit_indices(x, y, marginals, multi_indices, degree, q_norm) -> Chaos:
    bases = univariate_bases(marginals, degree)
    coefficients, loo_q2 = _least_squares(_design_matrix(multi_indices, bases, x), y)
    return Chaos(multi_indices, coefficients, bases, int(degree), float(q_norm), loo_q2)


#: Thresholds on a first fit's total index below which an input keeps its main effect but
#: loses its interactions (:func:`select_chaos`); 0 keeps every interaction.
SCREENING_THRESHOLDS = (0.0, 1e-3, 3e-3, 1e-2, 3e-2, 1e-1)


def select_chaos(x, y, marginals, max_degree: int, q_norm: float = 1.0, max_terms_ratio: float = 0.5) -> Chaos:
    """The least-squares chaos with the best leave-one-out Q2 among truncations that screen out
    the interactions of the inputs that barely matter, of degree 1..``max_degree``.

    A full total-degree basis grows as ``C(d + p, p)``: in ten inputs, degree 4 already has
    1,001 terms.  Yet a model whose variance sits in a few inputs needs the high-degree
    interactions of those only.  So: (1) the plain hyperbolic truncation of the lowest degree
    that fits (degree 2 if it has at most ``max_terms_ratio`` terms per run) gives each input's
    total index; (2) for each threshold of :data:`SCREENING_THRESHOLDS`, the inputs below it
    keep only their main effect (univariate terms up to the degree) and the others get the
    hyperbolic truncation of degree 1..``max_degree``, among the bases with at most
    ``max_terms_ratio`` terms per run; (3) the fit of least leave-one-out error is kept, a
    bigger basis having to earn its terms by 1e-4 of Q2.  ``chaos.multi_indices`` says which
    interactions were kept.

    The leave-one-out error measures prediction, not the indices: an input kept out of the
    interactions has its total index underestimated by its interaction share, which is why
    only inputs whose first-fit total index is below the threshold are screened.

    Reference: Blatman & Sudret (2011), J. Comput. Phys. 230, 2345-2367 (hyperbolic and
    screened truncations, leave-one-out selection).

    Example
    -------
    >>> import openturns as ot
    >>> x = np.random.default_rng(1).uniform(-1, 1, size=(40, 2))
    >>> select_chaos(x, x[:, 0] ** 2 + x[:, 1], [ot.Uniform(-1, 1)] * 2, max_degree=4).degree
    2
    """
    x, y = _checked(x, y, marginals)
    dimension = x.shape[1]
    limit = max_terms_ratio * x.shape[0]
    first = None
    for degree in (2, 1):
        if _multi_indices(dimension, degree, q_norm).shape[0] <= limit:
            first = fit_chaos(x, y, marginals, degree, q_norm)
            break
    if first is None:
        raise ValueError(f"{x.shape[0]} runs are too few for even a linear chaos in {dimension} inputs")
    _, total = chaos_sobol(first, [[i] for i in range(dimension)])
    best, tried = first, set()
    for threshold in SCREENING_THRESHOLDS:
        interacting = tuple(int(i) for i in np.flatnonzero(total >= threshold))
        if interacting in tried:
            continue
        tried.add(interacting)
        for degree in range(1, int(max_degree) + 1):
            multi_indices = _screened_indices(dimension, degree, q_norm, interacting)
            if multi_indices.shape[0] > limit:
                break
            chaos = _fit_indices(x, y, marginals, multi_indices, degree, q_norm)
            if chaos.loo_q2 > best.loo_q2 + 1e-4 * (chaos.multi_indices.shape[0] > best.multi_indices.shape[0]):
                best = chaos
    return best


def evaluate_chaos(chaos: Chaos, x) -> np.ndarray:
    """The surrogate's values at the rows of ``x`` (n, d)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    # in blocks of rows, so that each block's design matrix stays in cache
    rows = max(1, 2**18 // chaos.multi_indices.shape[0])
    blocks = [x[start:start + rows] for start in range(0, x.shape[0], rows)] or [x]
    return np.concatenate([_design_matrix(chaos.multi_indices, chaos.bases, block) @ chaos.coefficients
                           for block in blocks])


def chaos_gradient(chaos: Chaos, x) -> np.ndarray:
    """The surrogate's partial derivatives at the rows of ``x`` (n, d): shape (n, d).

    ``d/dx_i Psi_a = psi'_(a_i)(x_i) prod_(j != i) psi_(a_j)(x_j)``, over the terms in which
    ``x_i`` appears; the derivative of each orthonormal polynomial from its monomial
    coefficients.

    >>> import openturns as ot
    >>> x = np.random.default_rng(0).uniform(-1, 1, size=(30, 2))
    >>> chaos = fit_chaos(x, x[:, 0] ** 2 * x[:, 1], [ot.Uniform(-1, 1)] * 2, degree=3)
    >>> np.round(chaos_gradient(chaos, np.array([[0.5, 2.0]])), 6).tolist()   # (2 x0 x1, x0**2)
    [[2.0, 0.25]]
    """
    x = np.atleast_2d(np.asarray(x, dtype=float))
    indices = chaos.multi_indices
    if x.ndim != 2 or x.shape[1] != indices.shape[1]:
        raise ValueError(f"x must have shape (n, {indices.shape[1]}), got {x.shape}")
    gradient = np.zeros(x.shape)
    rows = max(1, 2**18 // indices.shape[0])
    for start in range(0, x.shape[0], rows):
        block = x[start:start + rows]
        # psi_k(x_i) and psi_k'(x_i) per input, k = 0..degree
        values = [np.polynomial.polynomial.polyval(block[:, i], table.T).T for i, table in enumerate(chaos.bases)]
        slopes = [np.polynomial.polynomial.polyval(block[:, i], np.polynomial.polynomial.polyder(table, axis=1).T).T
                  if table.shape[1] > 1 else np.zeros((block.shape[0], 1)) for i, table in enumerate(chaos.bases)]
        for i in range(indices.shape[1]):
            terms = np.flatnonzero(indices[:, i])
            if not terms.size:
                continue
            product = slopes[i][:, indices[terms, i]]
            for j in range(indices.shape[1]):
                used = indices[terms, j]
                if j != i and used.any():
                    product = product * values[j][:, used]
            gradient[start:start + rows, i] = product @ chaos.coefficients[terms]
    return gradient


def chaos_sobol(chaos: Chaos, groups) -> tuple[np.ndarray, np.ndarray]:
    """First-order and total Sobol' indices of groups of inputs, from the coefficients.

    ``groups`` is a list of lists of input columns (``[[0], [1], [2]]`` for
    single inputs).  Returns ``(s1, st)``, arrays of one index per group.

    Reference: Sudret (2008), Reliab. Eng. Syst. Saf. 93, 964-979, eq. (47)-(49).
    """
    squares = chaos.coefficients**2
    squares[0] = 0.0
    variance = squares.sum()
    if variance == 0.0:
        raise ValueError("the chaos has no variance")
    active = chaos.multi_indices > 0
    s1, st = [], []
    for group in groups:
        inside = np.zeros(active.shape[1], dtype=bool)
        inside[list(group)] = True
        touches = active[:, inside].any(axis=1)
        only = touches & ~active[:, ~inside].any(axis=1)
        s1.append(squares[only].sum() / variance)
        st.append(squares[touches].sum() / variance)
    return np.array(s1), np.array(st)


def bootstrap_sobol(chaos: Chaos, x, y, groups, n_bootstrap: int, seed: int,
                    conf_level: float = 0.95) -> dict[str, np.ndarray]:
    """Percentile intervals of :func:`chaos_sobol` by the bootstrap of the fit.

    The rows of the design ``(x, y)`` (those ``chaos`` was fitted on) are
    resampled with replacement ``n_bootstrap`` times, the same basis is refitted
    by least squares, and the indices recomputed.  Returns arrays per group:
    ``s1_low, s1_high, st_low, st_high``.

    Reference: Efron, B., Tibshirani, R. J. (1993). An Introduction to the
    Bootstrap, chapter 13 (percentile interval); Sudret (2008).
    """
    x, y = _checked(x, y, chaos.bases)
    matrix = _design_matrix(chaos.multi_indices, chaos.bases, x)
    rng = np.random.default_rng(seed)
    s1_all, st_all = [], []
    for _ in range(int(n_bootstrap)):
        rows = rng.integers(0, x.shape[0], size=x.shape[0])
        coefficients = np.linalg.lstsq(matrix[rows], y[rows], rcond=None)[0]
        replica = Chaos(chaos.multi_indices, coefficients, chaos.bases, chaos.degree, chaos.q_norm, np.nan)
        s1, st = chaos_sobol(replica, groups)
        s1_all.append(s1)
        st_all.append(st)
    tail = 100.0 * (1.0 - conf_level) / 2.0
    s1_low, s1_high = np.percentile(np.array(s1_all), [tail, 100.0 - tail], axis=0)
    st_low, st_high = np.percentile(np.array(st_all), [tail, 100.0 - tail], axis=0)
    return {"s1_low": s1_low, "s1_high": s1_high, "st_low": st_low, "st_high": st_high}


def _check_saltelli_layout(x: np.ndarray, groups, rows: int) -> None:
    """Refuse a design that is not blocks of ``A, AB^(1..G), B`` (each AB^g: A with group g's
    columns from B)."""
    if x.shape[0] % rows or x.shape[0] < 2 * rows:
        raise ValueError(f"a pick-freeze design has blocks of {rows} rows (A, one AB per group, B) and at "
                         f"least two blocks; got {x.shape[0]} rows")
    blocks = x.reshape(-1, rows, x.shape[1])
    a, b = blocks[:, 0], blocks[:, -1]
    for g, group in enumerate(groups):
        inside = np.zeros(x.shape[1], dtype=bool)
        inside[list(group)] = True
        expected = np.where(inside, b, a)
        if not np.allclose(blocks[:, 1 + g], expected, rtol=1e-12, atol=0.0):
            raise ValueError(f"row {g + 1} of each block must be A with group {g}'s columns from B "
                             "(the Saltelli layout of SALib's sample, without second order)")


def pick_freeze_sobol(chaos: Chaos, x, y, groups, n_folds: int = 10, n_bootstrap: int = 200, seed: int = 0,
                      conf_level: float = 0.95) -> dict[str, np.ndarray]:
    """The model's Sobol' indices on a pick-freeze design, with the chaos as control variate.

    The chaos' own indices (:func:`chaos_sobol`) are those of the polynomial, and miss
    whatever of the model it does not hold: a small input acting through the kinks of a
    max over peaks, screened down to its main effect, keeps ST = S1.  Here the model's
    runs correct them.  The design ``(x, y)`` is the Saltelli layout (SALib's ``sample``
    without second order): blocks of ``G + 2`` rows ``A, AB^(1..G), B``, ``AB^g`` being
    ``A`` with group ``g``'s inputs from ``B``.  For any function ``h`` of the inputs
    (Jansen 1999; Saltelli et al. 2010)

        V ST_g = 1/2 E[(f(A) - f(AB^g))**2],     V S1_g = E[f(B) (f(AB^g) - f(A))],

    and for the chaos ``h`` these expectations are known exactly from its coefficients
    (the sums of ``c_a**2`` over the terms touching ``g``, and over those in ``g`` only).
    So each expectation of the model is written as the chaos' exact value plus the sample
    mean of the difference, model minus chaos, on the design's blocks: a control variate,
    whose noise is that of the residual ``f - h`` only, and which is unbiased whatever
    the chaos misses.  The variance ``V`` is corrected the same way, from every run.

    The chaos used on a block must not have seen it (its residuals there would be shrunk
    by the fit), so the blocks are split into ``n_folds`` folds and each fold's
    corrections use the chaos' basis refitted by least squares on the other folds
    (cross-fitting); given those fits each fold's terms are independent of them, so the
    percentile interval of ``n_bootstrap`` resamples of the blocks is the estimate's.

    Returns arrays per group ``s1, s1_low, s1_high, st, st_low, st_high``, and
    ``st_chaos`` (the refitted chaoses' own total index, mean over folds) and ``q2``
    (out-of-fold, on runs each chaos did not see).

    References
    ----------
    Jansen, M. J. W. (1999). Analysis of variance designs for model output. Computer
    Physics Communications 117(1-2), 35-43.  Saltelli, A., et al. (2010). Variance based
    sensitivity analysis of model output. Computer Physics Communications 181(2),
    259-270.  Chernozhukov, V., et al. (2018). Double/debiased machine learning for
    treatment and structural parameters. The Econometrics Journal 21(1), C1-C68
    (cross-fitting).

    Example
    -------
    >>> import openturns as ot
    >>> rng = np.random.default_rng(0)
    >>> a, b = rng.uniform(-1, 1, (400, 2)), rng.uniform(-1, 1, (400, 2))
    >>> x = np.stack([a, np.column_stack([b[:, 0], a[:, 1]]), np.column_stack([a[:, 0], b[:, 1]]), b],
    ...              axis=1).reshape(-1, 2)
    >>> f = lambda x: x[:, 0] + x[:, 0] * x[:, 1]     # Var = 1/3 + 1/9: ST = 1, 1/4
    >>> chaos = fit_chaos(x, f(x), [ot.Uniform(-1, 1)] * 2, degree=1)   # no interaction term
    >>> np.round(chaos_sobol(chaos, [[0], [1]])[1], 2).tolist()
    [1.0, 0.0]
    >>> result = pick_freeze_sobol(chaos, x, f(x), [[0], [1]], seed=1)
    >>> bool(np.all((result["st_low"] <= [1.0, 0.25]) & ([1.0, 0.25] <= result["st_high"])))
    True
    """
    x, y = _checked(x, y, chaos.bases)
    groups = [list(g) for g in groups]
    rows = len(groups) + 2
    _check_saltelli_layout(x, groups, rows)
    n_blocks = x.shape[0] // rows
    n_folds = int(n_folds)
    if not 2 <= n_folds <= n_blocks:
        raise ValueError(f"n_folds must lie in 2..{n_blocks} (the blocks), got {n_folds}")
    matrix = _design_matrix(chaos.multi_indices, chaos.bases, x)
    active = chaos.multi_indices > 0
    touches, only = [], []
    for group in groups:
        inside = np.zeros(active.shape[1], dtype=bool)
        inside[group] = True
        touches.append(active[:, inside].any(axis=1))
        only.append(touches[-1] & ~active[:, ~inside].any(axis=1))
    touches, only = np.array(touches), np.array(only)
    # folds of whole blocks, in a seeded random order
    fold = np.empty(n_blocks, dtype=np.int64)
    fold[np.random.default_rng(seed).permutation(n_blocks)] = np.arange(n_blocks) % n_folds
    h = np.empty_like(y)
    exact_t = np.empty((n_blocks, len(groups)))
    exact_s = np.empty((n_blocks, len(groups)))
    exact_v = np.empty(n_blocks)
    mean = np.empty(n_blocks)
    st_chaos = np.zeros(len(groups))
    run_fold = np.repeat(fold, rows)
    for k in range(n_folds):
        train = run_fold != k
        coefficients = np.linalg.lstsq(matrix[train], y[train], rcond=None)[0]
        h[~train] = matrix[~train] @ coefficients
        squares = coefficients**2
        squares[0] = 0.0
        blocks = fold == k
        exact_t[blocks] = touches @ squares
        exact_s[blocks] = only @ squares
        exact_v[blocks] = squares.sum()
        mean[blocks] = coefficients[0]
        st_chaos += touches @ squares / squares.sum() * blocks.sum() / n_blocks
    # centred on one constant, so that the squares below do not lose digits
    centre = float(np.mean(y))
    f_blocks = (y - centre).reshape(n_blocks, rows)
    h_blocks = (h - centre).reshape(n_blocks, rows)
    c0 = mean - centre
    fa, fab, fb = f_blocks[:, :1], f_blocks[:, 1:-1], f_blocks[:, -1:]
    ha, hab, hb = h_blocks[:, :1], h_blocks[:, 1:-1], h_blocks[:, -1:]
    # per block: the total and first-order numerators, and the terms of the variance,
    # V = E[a] - E[e]**2 with a = V_h + c0**2 + f**2 - h**2 and e = c0 + f - h
    total = exact_t + 0.5 * ((fa - fab) ** 2 - (ha - hab) ** 2)
    first = exact_s + (fb - c0[:, None]) * (fab - fa) - (hb - c0[:, None]) * (hab - ha)
    second_moment = exact_v + c0**2 + np.mean(f_blocks**2 - h_blocks**2, axis=1)
    first_moment = c0 + np.mean(f_blocks - h_blocks, axis=1)

    def indices(picked):
        variance = second_moment[picked].mean() - first_moment[picked].mean() ** 2
        return first[picked].mean(axis=0) / variance, total[picked].mean(axis=0) / variance

    s1, st = indices(np.arange(n_blocks))
    rng = np.random.default_rng(seed + 1)
    replicas = [indices(rng.integers(0, n_blocks, n_blocks)) for _ in range(int(n_bootstrap))]
    tail = 100.0 * (1.0 - conf_level) / 2.0
    s1_low, s1_high = np.percentile([r[0] for r in replicas], [tail, 100.0 - tail], axis=0)
    st_low, st_high = np.percentile([r[1] for r in replicas], [tail, 100.0 - tail], axis=0)
    return {"s1": s1, "s1_low": s1_low, "s1_high": s1_high, "st": st, "st_low": st_low, "st_high": st_high,
            "st_chaos": st_chaos, "q2": validate(y, h)["q2"]}


def validate(y_true, y_predicted) -> dict[str, float]:
    """``q2``, ``rmse`` and ``max_abs_error`` of predictions on runs the fit did not see.

    >>> validate([1.0, 2.0, 3.0], [1.0, 2.5, 3.0])["max_abs_error"]
    0.5
    """
    y_true = np.asarray(y_true, dtype=float)
    y_predicted = np.asarray(y_predicted, dtype=float)
    errors = y_predicted - y_true
    spread = np.sum((y_true - y_true.mean()) ** 2)
    return {"q2": float(1.0 - np.sum(errors**2) / spread) if spread > 0 else float("nan"),
            "rmse": float(np.sqrt(np.mean(errors**2))), "max_abs_error": float(np.max(np.abs(errors)))}
