"""Small probabilities of failure: FORM design point and importance sampling in standard space.

Standard space.  With independent inputs ``x_i ~ F_i`` (uniform, normal,
truncated normal: bounded or not), the isoprobabilistic transform
``x_i = F_i^-1(Phi(u_i))`` maps independent standard normal ``u`` onto the
inputs' joint distribution (the Rosenblatt transform of independent
inputs, which is also Nataf's): :func:`to_physical`, :func:`to_standard`.  A
failure is ``g(u) > 0`` for a limit state ``g`` (the margin by which a
metric exceeds its limit), and ``P_f = P(g(U) > 0)``.

FORM.  The design point ``u*`` is the point of the failure domain nearest
the origin, ``min |u|`` subject to ``g(u) >= 0``; ``beta = |u*|`` and
``P_f ~ Phi(-beta)`` if the boundary were a plane (:func:`form`).  Here it
is found on a cheap surrogate, and only serves to centre the sampling.

Importance sampling.  ``u`` is drawn from a mixture of unit normals centred
on the design points of the limits, ``h(u) = sum_k pi_k phi(u - u*_k)``, and
``P_f = E_h[1(g(u) > 0) phi(u) / h(u)]`` estimated by the sample mean, with
its coefficient of variation ``sd(w 1) / (sqrt(n) P_f)``
(:func:`importance_sampling`).  One sample of the true model gives every
limit's probability and the joint one (any limit failed), since the
mixture covers each limit's failure domain.  Bounded inputs need no
special care: a ``u`` far out maps to the support's bound.

References
----------
Hasofer, A. M., Lind, N. C. (1974). Exact and invariant second-moment
code format. J. Eng. Mech. Div. 100(1), 111-121 (FORM).
Lemaire, M. (2009). Structural Reliability. Wiley-ISTE, chapters 4, 7 and 9
(isoprobabilistic transforms, FORM, importance sampling).
Au, S.-K., Beck, J. L. (1999). A new adaptive importance sampling scheme
for reliability calculations. Struct. Saf. 21(2), 135-158 (mixtures of
design-point densities).

Example
-------
>>> from scipy.stats import norm
>>> level = norm.isf(1e-4)                         # P(u_0 > 3.719) = 1e-4
>>> margin = lambda u: (u[:, :1] - level)           # one limit
>>> u_star, beta = form(lambda u: margin(u)[:, 0], start=np.array([4.0, 1.0]))
>>> round(beta, 3)
3.719
>>> result = importance_sampling(margin, [u_star], n_samples=2000, seed=1)
>>> bool(abs(result.probability[0] / 1e-4 - 1) < 3 * result.cov[0]), bool(result.cov[0] < 0.1)
(True, True)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.special import logsumexp
from scipy.stats import norm

__all__ = ["ImportanceSamplingResult", "equivalent_cpk", "form", "importance_sampling", "probability_interval",
           "to_physical", "to_standard"]


def to_physical(u, marginals) -> np.ndarray:
    """``x_i = F_i^-1(Phi(u_i))`` column by column; ``marginals`` are frozen scipy distributions.

    The upper half goes through the survival functions, so that ``u = 8``
    (``Phi = 1 - 6e-16``) still maps inside an unbounded tail.

    >>> from scipy.stats import uniform
    >>> to_physical(np.array([[0.0, 0.0]]), [uniform(0, 10), norm(5, 2)]).tolist()
    [[5.0, 5.0]]
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    if u.shape[1] != len(marginals):
        raise ValueError(f"u must have {len(marginals)} columns, got shape {u.shape}")
    x = np.empty_like(u)
    for i, marginal in enumerate(marginals):
        upper = u[:, i] > 0
        x[upper, i] = marginal.isf(norm.sf(u[upper, i]))
        x[~upper, i] = marginal.ppf(norm.cdf(u[~upper, i]))
    return x


def to_standard(x, marginals) -> np.ndarray:
    """The inverse of :func:`to_physical`: ``u_i = Phi^-1(F_i(x_i))``."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    u = np.empty_like(x)
    for i, marginal in enumerate(marginals):
        below, above = marginal.cdf(x[:, i]), marginal.sf(x[:, i])
        upper = above < below   # the upper half through the survival function, as to_physical
        u[:, i] = np.where(upper, norm.isf(np.clip(above, 1e-300, 1.0)), norm.ppf(np.clip(below, 1e-300, 1.0)))
    return u


def form(limit_state, start, tolerance: float = 1e-6) -> tuple[np.ndarray | None, float]:
    """The FORM design point: ``min |u|`` subject to ``limit_state(u) >= 0``, by SLSQP from ``start``.

    ``limit_state`` maps an (n, d) array of standard points to (n,) margins
    (failure where positive).  Returns ``(u_star, beta)``, or ``(None, inf)``
    if no failure point was reached (the limit cannot be exceeded, as far as
    ``limit_state`` knows).

    Reference: Hasofer & Lind (1974); Lemaire (2009), chapter 7.
    """
    start = np.asarray(start, dtype=float)

    def margin(u):
        return float(limit_state(u[None, :])[0])

    solution = optimize.minimize(lambda u: 0.5 * u @ u, start, jac=lambda u: u, method="SLSQP",
                                 constraints=[{"type": "ineq", "fun": margin}],
                                 options={"maxiter": 200, "ftol": 1e-10})
    u_star = solution.x
    if margin(u_star) < -tolerance:
        return None, float("inf")
    return u_star, float(np.linalg.norm(u_star))


@dataclass(frozen=True)
class ImportanceSamplingResult:
    """Result of :func:`importance_sampling`: per limit, then jointly (last entry, any limit failed).

    ``probability`` and ``cov`` (coefficient of variation of the estimate),
    arrays of ``k + 1``; ``n_failed`` the failing samples of each; ``u`` the
    sampled standard points and ``weights`` their likelihood ratios; ``failed``
    (n, k + 1) which samples failed; ``from_density`` (n,) which were drawn from
    the defensive component, the input density itself: alone, a crude Monte Carlo
    sample."""

    probability: np.ndarray
    cov: np.ndarray
    n_failed: np.ndarray
    u: np.ndarray
    weights: np.ndarray
    failed: np.ndarray | None = None
    from_density: np.ndarray | None = None


def importance_sampling(limit_states, centres, n_samples: int, seed: int,
                        mixture_weights=None, defensive: float = 0.1) -> ImportanceSamplingResult:
    """Failure probabilities by importance sampling around design points.

    ``limit_states`` maps an (n, d) array of standard points to an (n, k)
    array of margins (limit j failed where column j > 0, +inf where the sample
    could not be evaluated, which counts as failed); it is called once, on the
    whole sample, so that an expensive model can run it in parallel.
    ``centres`` are the design points (d,) of the mixture, weighted by
    ``mixture_weights`` (default equal).

    The mixture is defensive: a share ``defensive`` of the sample is drawn from
    the input density itself (a component at the origin).  A failure far from
    every design point (another failure mode than the ones found, on the
    other side of the origin) then has a likelihood ratio of at most
    1 / ``defensive``, where without it the ratio grows as exp(-u.c) and one such
    sample can dominate the estimate: a verification of a 0.27 % target saw a
    weight of 143 against a median of 0.04.  The price is that share of the
    sample, which rarely fails (Hesterberg 1995).  ``defensive=0`` gives the plain
    mixture.

    Reference: Lemaire (2009), chapter 9; Au & Beck (1999); Hesterberg, T.
    (1995). Weighted average importance sampling and defensive mixture
    distributions. Technometrics 37(2), 185-194.
    """
    centres = np.atleast_2d(np.asarray(centres, dtype=float))
    n_centres, dimension = centres.shape
    pi = np.full(n_centres, 1.0 / n_centres) if mixture_weights is None else np.asarray(mixture_weights, float)
    if pi.shape != (n_centres,) or np.any(pi < 0) or not np.isclose(pi.sum(), 1.0):
        raise ValueError("mixture_weights must be non-negative, one per centre, summing to 1")
    if int(n_samples) < 2:
        raise ValueError(f"n_samples must be >= 2, got {n_samples!r}")
    if not 0.0 <= defensive < 1.0:
        raise ValueError(f"defensive must be in [0, 1), got {defensive!r}")
    if defensive > 0.0:
        centres = np.vstack([np.zeros(dimension), centres])
        pi = np.concatenate([[defensive], (1.0 - defensive) * pi])
        n_centres += 1
    rng = np.random.default_rng(seed)
    component = rng.choice(n_centres, size=int(n_samples), p=pi)
    u = centres[component] + rng.standard_normal((int(n_samples), dimension))
    # phi(u) / sum_k pi_k phi(u - c_k), in logarithms (the normalisations cancel)
    log_h = logsumexp(np.log(np.clip(pi, 1e-300, None))[None, :]
                      - 0.5 * np.sum((u[:, None, :] - centres[None, :, :]) ** 2, axis=2), axis=1)
    weights = np.exp(-0.5 * np.sum(u**2, axis=1) - log_h)
    margins = np.asarray(limit_states(u), dtype=float)
    if margins.ndim == 1:
        margins = margins[:, None]
    # +inf is a sample known to fail (a model run that did not converge is out of spec); NaN says nothing
    if margins.shape[0] != u.shape[0] or np.isnan(margins).any() or (margins == -np.inf).any():
        raise ValueError("limit_states must return one row of margins per sample, finite or +inf (failed)")
    failed = np.column_stack([margins > 0, (margins > 0).any(axis=1)])
    terms = failed * weights[:, None]
    probability = terms.mean(axis=0)
    spread = terms.std(axis=0, ddof=1) / np.sqrt(u.shape[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        cov = np.where(probability > 0, spread / probability, np.inf)
    from_density = component == 0 if defensive > 0.0 else np.zeros(u.shape[0], dtype=bool)
    return ImportanceSamplingResult(probability, cov, failed.sum(axis=0), u, weights, failed, from_density)


def probability_interval(probability, cov, conf_level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Normal-approximation interval ``P (1 -+ z cov)`` of a sampled probability, cut at 0.

    >>> [round(float(v), 6) for v in probability_interval(1e-4, 0.1)]
    [8e-05, 0.00012]
    """
    probability = np.asarray(probability, dtype=float)
    half = float(norm.ppf(0.5 + conf_level / 2)) * np.asarray(cov, dtype=float) * probability
    half = np.where(np.isfinite(half), half, 0.0)
    return np.clip(probability - half, 0.0, None), probability + half


def equivalent_cpk(probability) -> np.ndarray:
    """The capability whose one-sided normal tail is ``probability``: ``Phi^-1(1 - P) / 3``.

    >>> round(float(equivalent_cpk(1.35e-3)), 3)     # 3 sigma to the limit
    1.0
    """
    return norm.isf(np.asarray(probability, dtype=float)) / 3.0
