"""Tolerance allocation: the widths of least cost whose failure probability meets a target.

Each error type ``i`` has a tolerance width ``W_i`` (the width of its
distribution) and a scale factor ``s_i`` applied to it about zero (every
value drawn from the type's distribution multiplied by ``s_i``).  The cost of
a tolerance grows as it tightens, ``cost_i = w_i / (s_i W_i)`` (the classical
reciprocal cost model), so the cost relative to today's widths is

    C(s) = sum_i w_i / s_i / sum_i w_i,      C(1) = 1.

:func:`allocate` minimises ``C(s)`` subject to ``P_f(s) <= P_target`` with
SLSQP on ``log s`` within bounds, ``P_f`` a smooth estimate of the failure
probability (:func:`smoothed_probability` of a fixed-seed sample, so that the
optimiser sees a differentiable function, with its exact gradient where the
margins' derivatives are known).  An infeasible target (``P_f`` at
the tightest widths still above it) is reported as such, with the best
probability reached.

For a linear stack ``y = sum_i a_i x_i`` with normal ``x_i`` of standard
deviation ``s_i sigma_i``, an upper limit ``U`` and ``z = Phi^-1(1 - P_target)``,
the optimum has the closed form ``s_i = c (w_i / (a_i sigma_i)**2)**(1/3)``
with ``c`` such that ``sum_i (a_i sigma_i s_i)**2 = (U / z)**2`` (Lagrange's
condition ``w_i / s_i**2 = 2 lambda a_i**2 sigma_i**2 s_i``); the tests check
:func:`allocate` against it.

Reference: Chase, K. W., Greenwood, W. H., Loosli, B. G., Hauglund, L. F.
(1990). Least cost tolerance allocation for mechanical assemblies with
automated process selection. Manufacturing Review 3(1), 49-59; Spotts,
M. F. (1973). Allocation of tolerances to minimize cost of assembly. J. Eng.
Ind. 95(3), 762-764 (the reciprocal cost model).

:func:`allocate_verified` wraps :func:`allocate` for a surrogate ``P_f``: it
verifies each answer on the true model, and while the verified probability
exceeds the target it aims the surrogate lower by the ratio of predicted to
verified probability and allocates again.

Example
-------
>>> from scipy.stats import norm
>>> sigma = np.array([1.0, 2.0])
>>> p_f = lambda s: norm.sf(10.0 / np.sqrt(np.sum((sigma * s) ** 2)))
>>> result = allocate(p_f, [1.0, 1.0], target_probability=1e-3, bounds=(0.1, 10.0))
>>> result.feasible, round(float(p_f(result.scales)) / 1e-3, 3)
(True, 1.0)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize
from scipy.stats import norm

__all__ = ["AllocationResult", "VerifiedRound", "allocate", "allocate_verified", "meets_target", "relative_cost",
           "smoothed_probability"]


#: A probability within this relative excess of its target meets it (SLSQP meets its
#: constraint to about this; a verified probability is judged the same way).
MET_WITHIN = 1e-3


def meets_target(probability: float, target_probability: float) -> bool:
    """Whether a failure probability meets its target, within :data:`MET_WITHIN`.

    >>> meets_target(1.0005e-3, 1e-3), meets_target(1.01e-3, 1e-3)
    (True, False)
    """
    return bool(probability <= target_probability * (1 + MET_WITHIN))


def relative_cost(scales, weights) -> float:
    """``sum_i w_i / s_i / sum_i w_i``: the reciprocal cost relative to the current widths.

    >>> relative_cost([2.0, 1.0], [1.0, 1.0])
    0.75
    """
    scales = np.asarray(scales, dtype=float)
    weights = np.asarray(weights, dtype=float)
    return float(np.sum(weights / scales) / np.sum(weights))


def smoothed_probability(margins, bandwidth: float, margin_gradients=None):
    """``mean Phi(max_k margin_k / bandwidth)``: the fraction of a sample failing any limit
    (margin > 0), each indicator smoothed over ``bandwidth`` so that it moves continuously
    with the widths.  ``bandwidth -> 0`` gives the plain fraction.

    With ``margin_gradients`` (n, k, p), the derivatives of each margin in ``p`` parameters,
    returns ``(probability, gradient)``, the gradient (p,) exact for the smoothed estimate:
    ``mean phi(m / b) / b * dm/dtheta``, ``m`` the largest margin of each unit.

    >>> smoothed_probability(np.array([[-1.0], [1.0]]), 1e-6)
    0.5
    >>> p, g = smoothed_probability(np.array([[0.0]]), 1.0, np.array([[[2.0]]]))
    >>> round(p, 3), np.round(g, 4).tolist()           # phi(0) = 0.3989
    (0.5, [0.7979])
    """
    margins = np.asarray(margins, dtype=float)
    if margins.ndim == 1:
        margins = margins[:, None]
    worst = margins.max(axis=1)
    probability = float(np.mean(norm.cdf(worst / bandwidth)))
    if margin_gradients is None:
        return probability
    margin_gradients = np.asarray(margin_gradients, dtype=float)
    if margin_gradients.ndim != 3 or margin_gradients.shape[:2] != margins.shape:
        raise ValueError(f"margin_gradients must have shape {margins.shape} + (p,), got {margin_gradients.shape}")
    # the gradient of the largest margin of each unit (the max is smooth almost everywhere)
    active = margin_gradients[np.arange(margins.shape[0]), margins.argmax(axis=1)]
    return probability, (norm.pdf(worst / bandwidth) / bandwidth) @ active / margins.shape[0]


@dataclass
class AllocationResult:
    """Result of :func:`allocate`.

    ``scales`` the allocated scale factors; ``cost`` their :func:`relative_cost`;
    ``probability`` the failure probability there; ``feasible`` whether it meets the
    target; ``converged`` whether the optimiser met its stopping test (a feasible answer
    that did not converge is a feasible point, not the least cost); ``iterations`` the
    optimiser's; ``message`` what happened; ``path`` the optimiser's iterates, rows
    ``(cost, probability, *scales)``, starting with the current widths."""

    scales: np.ndarray
    cost: float
    probability: float
    feasible: bool
    message: str
    path: np.ndarray = field(repr=False, default_factory=lambda: np.empty((0, 0)))
    converged: bool = False
    iterations: int = 0


def allocate(failure_probability, weights, target_probability: float, bounds=(0.25, 2.0),
             start=None, max_iterations: int = 100, gradient=None) -> AllocationResult:
    """Least-cost scale factors with ``failure_probability(s) <= target_probability``.

    SLSQP on ``t = log s`` (the cost is convex in t, and a factor of two is the same step
    at any width), the constraint written in decades of probability,
    ``log10 P_target - log10 P_f(s) >= 0``, so that objective and constraint are both of
    order one near the answer.  With ``gradient`` both have exact derivatives; without it
    SLSQP differences ``failure_probability`` (k + 1 calls per step).

    Parameters
    ----------
    failure_probability : callable
        ``s (k,) -> P_f``, smooth in ``s`` (e.g. :func:`smoothed_probability` of a
        fixed sample through a surrogate).
    weights : array_like, shape (k,)
        Cost weights ``w_i > 0``.
    target_probability : float
        The largest acceptable failure probability (1 - target yield).
    bounds : (float, float)
        The range of every scale factor.
    start : array_like, optional
        Starting scales (default: 1, today's widths, clipped to the bounds).
    max_iterations : int
        SLSQP's; an optimisation stopped there is reported as not converged.
    gradient : callable, optional
        ``s (k,) -> (P_f, dP_f/ds (k,))``, the probability and its gradient at once.

    Reference: Chase et al. (1990); Spotts (1973); Kraft, D. (1988). A software package
    for sequential quadratic programming. DFVLR-FB 88-28 (SLSQP).
    """
    weights = np.asarray(weights, dtype=float)
    low, high = float(bounds[0]), float(bounds[1])
    if not (0 < low < high) or weights.ndim != 1 or np.any(weights <= 0):
        raise ValueError("bounds must be 0 < low < high and weights positive")
    if not 0 < target_probability < 1:
        raise ValueError(f"target_probability must lie in (0, 1), got {target_probability!r}")
    start = np.clip(np.ones_like(weights) if start is None else np.asarray(start, dtype=float), low, high)
    log_target = np.log10(target_probability)
    path = []
    last = {}

    def evaluate(t):
        """P_f and, with ``gradient``, dP_f/dt at t (the last point kept: SLSQP asks twice)."""
        key = np.asarray(t, dtype=float).tobytes()
        if last.get("key") != key:
            scales = np.exp(t)
            if gradient is None:
                last.update(key=key, p=float(failure_probability(scales)), dp=None)
            else:
                p, dp_ds = gradient(scales)
                last.update(key=key, p=float(p), dp=np.asarray(dp_ds, dtype=float) * scales)
        return last["p"], last["dp"]

    def record(t):
        path.append([relative_cost(np.exp(t), weights), evaluate(t)[0], *np.exp(t)])

    def margin(t):   # >= 0 where the target is met, in decades of probability
        return log_target - np.log10(max(evaluate(t)[0], 1e-300))

    def margin_gradient(t):
        p, dp = evaluate(t)
        return -dp / (max(p, 1e-300) * np.log(10.0))

    record(np.log(start))
    tightest = np.full_like(weights, low)
    p_tightest = evaluate(np.log(tightest))[0]
    if p_tightest > target_probability:
        record(np.log(tightest))
        return AllocationResult(tightest, relative_cost(tightest, weights), p_tightest, False,
                                f"infeasible: even every tolerance at {low:g} x its width fails "
                                f"{p_tightest:.3g} > {target_probability:.3g}; best yield {1 - p_tightest:.6g}",
                                np.array(path), converged=True)
    constraint = {"type": "ineq", "fun": margin}
    if gradient is not None:
        constraint["jac"] = margin_gradient
    solution = optimize.minimize(
        lambda t: relative_cost(np.exp(t), weights), np.log(start),
        jac=lambda t: -weights * np.exp(-t) / weights.sum(), method="SLSQP",
        bounds=[(np.log(low), np.log(high))] * weights.size,
        constraints=[constraint], callback=record,
        options={"maxiter": int(max_iterations), "ftol": 1e-9, "eps": 1e-4})
    scales = np.exp(solution.x)
    probability = evaluate(solution.x)[0]
    feasible = meets_target(probability, target_probability)
    converged = bool(solution.success and feasible)
    iterations = int(solution.nit)
    if converged:
        message = f"optimum found: SLSQP converged in {iterations} iterations"
    elif feasible:
        message = (f"NOT CONVERGED: SLSQP stopped after {iterations} iterations ({solution.message}); "
                   "the widths meet the target but are not shown to be the least cost")
    else:   # fall back on the tightest, which is feasible
        scales, probability = tightest, p_tightest
        message = (f"NOT CONVERGED: SLSQP stopped after {iterations} iterations ({solution.message}) at an "
                   f"infeasible point; the answer is every tolerance at {low:g} x its width")
    record(np.log(scales))
    return AllocationResult(scales, relative_cost(scales, weights), probability, True, message, np.array(path),
                            converged=converged, iterations=iterations)


@dataclass
class VerifiedRound:
    """One round of :func:`allocate_verified`: the surrogate's target ``surrogate_target``
    (a failure probability), the allocation made for it (``result``, an
    :class:`AllocationResult`), and the verified failure probability there with its
    interval and coefficient of variation (``probability``, ``low``, ``high``, ``cov``)."""

    surrogate_target: float
    result: AllocationResult
    probability: float
    low: float
    high: float
    cov: float


def allocate_verified(failure_probability, verify, weights, target_probability: float, max_corrections: int = 2,
                      bounds=(0.25, 2.0), gradient=None, least_ratio: float = 0.05,
                      actionable_cov: float = 0.5) -> list[VerifiedRound]:
    """:func:`allocate` on a surrogate's ``failure_probability``, each answer verified on
    the true model, and tightened where the surrogate is optimistic in the tail.

    Round 0 allocates for ``target_probability``.  While the verified probability ``v`` of
    the last answer exceeds the target (its estimate, not only its interval: the widths
    are for the analyst to meet the target with), and is an estimate to act on (its
    coefficient of variation at most ``actionable_cov``: a rare-event estimate made of a
    few large weights says little, and correcting on it chases its noise), at most
    ``max_corrections`` times, the next round aims the surrogate at ``target * p / v``,
    ``p`` the surrogate's probability at the last answer: if the surrogate's error near the
    answer is a factor ``v / p``, that target makes the true probability the target.  Each round starts from the last
    answer.  The factor ``p / v`` is kept within ``[least_ratio, 1]``: a verification that
    finds fewer failures than the surrogate does not open the widths, since a rare-event
    estimate aimed where the surrogate sees the failures can miss those it does not see,
    with an interval that does not show it.

    Parameters
    ----------
    failure_probability, weights, target_probability, bounds, gradient
        As for :func:`allocate`.
    verify : callable
        ``(scales (k,), round) -> (probability, low, high, cov)``, the true model's failure
        probability at ``scales``, its interval and coefficient of variation, estimated
        afresh in each round.
    max_corrections : int
        The most rounds after the first.
    actionable_cov : float
        The largest coefficient of variation of a verified estimate that is corrected on.

    Returns the rounds (:class:`VerifiedRound`), the answer last; an infeasible answer is
    not corrected (its widths are already the tightest).

    Example: a surrogate that sees a third of the true failures.

    >>> from scipy.stats import norm
    >>> sigma = np.array([1.0, 2.0])
    >>> true_p = lambda s: norm.sf(8.0 / np.sqrt(np.sum((sigma * s) ** 2)))
    >>> exact = lambda s, r: (true_p(s), true_p(s), true_p(s), 0.0)
    >>> rounds = allocate_verified(lambda s: true_p(s) / 3, exact, [1.0, 1.0], 1e-3, bounds=(0.1, 10.0))
    >>> len(rounds), round(float(true_p(rounds[-1].result.scales)) / 1e-3, 3)
    (2, 1.0)
    """
    if int(max_corrections) != max_corrections or max_corrections < 0:
        raise ValueError(f"max_corrections must be an integer >= 0, got {max_corrections!r}")
    if not 0 < least_ratio <= 1:
        raise ValueError(f"least_ratio must lie in (0, 1], got {least_ratio!r}")
    rounds = []
    surrogate_target, start = target_probability, None
    for k in range(int(max_corrections) + 1):
        result = allocate(failure_probability, weights, surrogate_target, bounds=bounds, start=start,
                          gradient=gradient)
        probability, low, high, cov = (float(x) for x in verify(result.scales, k))
        rounds.append(VerifiedRound(surrogate_target, result, probability, low, high, cov))
        if not result.feasible or meets_target(probability, target_probability) or not cov <= actionable_cov:
            break
        ratio = min(1.0, max(least_ratio, result.probability / probability))
        surrogate_target, start = target_probability * ratio, result.scales
    return rounds
