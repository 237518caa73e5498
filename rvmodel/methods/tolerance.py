"""Tolerance statistics of a metric against an upper specification limit.

The metrics of a reducer's accuracy (``max |TE|``, peak-to-peak TE, in
arcsec) are non-negative and only an upper specification limit USL applies:
a unit conforms when ``metric <= USL``.  Everything here is therefore
one-sided.  Two views are offered:

* Monte Carlo: :func:`tolerance_summary` of metric samples obtained by
  drawing every tolerance from its distribution and running the model;
* linear stacks: :func:`worst_case_stack` and :func:`rss_stack` from local
  sensitivities, the classical designer's estimates to compare against.

:func:`limit_yield` generalises the Monte Carlo view to any metric with a
lower and/or upper limit (a torsional rigidity has a lower one), with
intervals: the exact (Clopper-Pearson) binomial interval of the yield
(:func:`binomial_interval`) and the normal-theory interval of Cpk
(:func:`cpk_interval`, Bissell 1990).

References
----------
Montgomery, D. C. (2013). Introduction to Statistical Quality Control,
7th ed. Wiley, section 8.3 (process capability ratios, one-sided Cpu).
Fortini, E. T. (1967). Dimensioning for Interchangeable Manufacture.
Industrial Press (worst-case and root-sum-square stacking).
Clopper, C. J., Pearson, E. S. (1934). The use of confidence or fiducial
limits illustrated in the case of the binomial. Biometrika 26(4), 404-413.
Bissell, A. F. (1990). How reliable is your capability index? Applied
Statistics 39(3), 331-340.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

# scipy.stats is imported in the functions that use it: it costs most of a second, and
# every workflow job imports this module (for the tables' columns), most of them without calling it.

__all__ = ["LimitYield", "ToleranceSummary", "binomial_interval", "cpk_interval", "limit_yield", "rss_stack",
           "tolerance_summary", "worst_case_stack"]

# The 0.135 % and 99.865 % points are the mean -+ 3 sigma of a normal
# distribution, i.e. the natural tolerance limits of the process.
_PERCENTILES = (0.135, 50.0, 99.865)


@dataclass(frozen=True)
class ToleranceSummary:
    """Result of :func:`tolerance_summary`; all values in the metric's unit.

    Attributes
    ----------
    n : int
        Number of samples.
    mean, std : float
        Sample mean and standard deviation (``ddof=1``).
    p0_135, p50, p99_865 : float
        Empirical 0.135 %, 50 % and 99.865 % percentiles (linear
        interpolation), the non-parametric counterparts of mean -+ 3 sigma.
    usl : float
        The upper specification limit.
    yield_fraction : float
        Fraction of samples with ``metric <= usl``.
    ppm_out_of_spec : float
        Empirical parts per million above the USL, ``1e6 (1 - yield)``.
    ppm_out_of_spec_normal : float
        Parts per million above the USL of the normal distribution fitted by
        mean and std, ``1e6 * norm.sf(usl, mean, std)``.
    cpk : float
        One-sided upper capability ``(usl - mean) / (3 std)``.
    """

    n: int
    mean: float
    std: float
    p0_135: float
    p50: float
    p99_865: float
    usl: float
    yield_fraction: float
    ppm_out_of_spec: float
    ppm_out_of_spec_normal: float
    cpk: float

    def as_dict(self) -> dict:
        """The fields as a plain dict (e.g. one row of a results table)."""
        return asdict(self)


def tolerance_summary(samples, usl: float) -> ToleranceSummary:
    """Monte Carlo yield, ppm and capability of a metric with an upper limit.

    The capability index is the one-sided upper ratio of Montgomery (2013),
    ``Cpk = Cpu = (USL - mean) / (3 std)``: there is no lower limit, since
    the metric is bounded below by zero.  For a normally distributed metric,
    ``ppm_out_of_spec_normal = 1e6 * Phi(-3 Cpk)``; comparing it with the
    empirical ppm shows whether the normal fit may be trusted in the tail
    (a max-over-peaks metric is usually skewed, and then it may not).

    Degenerate case: with ``std == 0`` all samples coincide, and
    ``Cpk = +inf`` if ``mean < usl``, ``0`` if ``mean == usl`` (the limit of
    the ratio for vanishing margin) and ``-inf`` if ``mean > usl``; the
    normal-fit ppm is then 0 or 1e6, the point mass being in or out of spec.

    The empirical tail percentiles and ppm need many samples to mean
    anything: 0.135 % of ``n`` samples lie beyond ``p99_865``, so ``n`` of a
    few thousand at least.

    Parameters
    ----------
    samples : array_like, shape (n,)
        Metric values, ``n >= 2``, all finite.
    usl : float
        Upper specification limit, in the unit of the samples.

    Returns
    -------
    ToleranceSummary

    Reference: Montgomery, D. C. (2013). Introduction to Statistical Quality
    Control, 7th ed., section 8.3.

    Examples
    --------
    >>> s = tolerance_summary([1.0, 2.0, 3.0, 4.0, 5.0], usl=4.5)
    >>> s.mean, round(s.std, 4), s.yield_fraction, round(s.cpk, 4)
    (3.0, 1.5811, 0.8, 0.3162)
    """
    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 1 or samples.size < 2:
        raise ValueError(f"samples must be a 1-D array of at least 2 values, got shape {samples.shape}")
    n_bad = int(np.count_nonzero(~np.isfinite(samples)))
    if n_bad:
        raise ValueError(f"samples must be finite; {n_bad} are not (failed runs must be handled first)")
    if np.ndim(usl) != 0 or not np.isfinite(usl):
        raise ValueError(f"usl must be a finite number, got {usl!r}")
    usl = float(usl)

    mean = float(np.mean(samples))
    # A constant sample would give a std of a few ulps from the mean's
    # round-off; test the data, not the arithmetic, for degeneracy.
    std = 0.0 if np.ptp(samples) == 0.0 else float(np.std(samples, ddof=1))
    p_low, p_mid, p_high = np.percentile(samples, _PERCENTILES)
    yield_fraction = float(np.count_nonzero(samples <= usl)) / samples.size

    if std > 0.0:
        from scipy.stats import norm
        ppm_normal = 1e6 * float(norm.sf(usl, loc=mean, scale=std))
        cpk = (usl - mean) / (3.0 * std)
    else:
        ppm_normal = 0.0 if mean <= usl else 1e6
        cpk = float(np.inf) if mean < usl else (0.0 if mean == usl else float(-np.inf))

    return ToleranceSummary(
        n=int(samples.size),
        mean=mean,
        std=std,
        p0_135=float(p_low),
        p50=float(p_mid),
        p99_865=float(p_high),
        usl=usl,
        yield_fraction=yield_fraction,
        ppm_out_of_spec=1e6 * (1.0 - yield_fraction),
        ppm_out_of_spec_normal=ppm_normal,
        cpk=float(cpk),
    )


def worst_case_stack(sensitivities, tolerances, nominal: float = 0.0) -> float:
    """Worst-case (arithmetic) tolerance stack of a linearised metric.

    ``nominal + sum_i |S_i| t_i``: every deviation at the end of its
    tolerance band, each in the direction that increases the metric.

    Parameters
    ----------
    sensitivities : array_like, shape (n,)
        Local sensitivities ``S_i = d metric / d x_i`` (e.g. arcsec per um).
    tolerances : array_like, shape (n,)
        Tolerance half-widths ``t_i`` (the band is ``x_i0 -+ t_i``), in the
        unit of ``x_i``; non-negative.
    nominal : float
        Metric at the nominal design.

    Returns
    -------
    float

    Reference: Fortini (1967), Dimensioning for Interchangeable Manufacture.

    Examples
    --------
    >>> worst_case_stack([2.0, -1.0], [3.0, 4.0], nominal=1.0)
    11.0
    """
    sensitivities, tolerances = _stack_inputs(sensitivities, tolerances, nominal)
    return float(nominal + np.sum(np.abs(sensitivities) * tolerances))


def rss_stack(
    sensitivities,
    tolerances,
    nominal: float = 0.0,
    *,
    tolerance_sigmas: float = 3.0,
    result_sigmas: float = 3.0,
) -> float:
    """Root-sum-square (statistical) tolerance stack of a linearised metric.

    Each half-width ``t_i`` is taken to span ``tolerance_sigmas`` standard
    deviations of an independent deviation, ``sigma_i = t_i /
    tolerance_sigmas``; the metric's standard deviation is then
    ``sqrt(sum_i (S_i sigma_i)**2)`` and the stack returns ``nominal +
    result_sigmas`` of them.  With the default 3 and 3 (tolerances are
    +-3 sigma, the result is the +3 sigma point) this is the textbook
    ``nominal + sqrt(sum_i (S_i t_i)**2)``.  A deviation uniform over its
    band has ``tolerance_sigmas = sqrt(3)``.

    It never exceeds :func:`worst_case_stack` when
    ``result_sigmas <= tolerance_sigmas`` (a 2-norm is at most the 1-norm).

    Parameters
    ----------
    sensitivities : array_like, shape (n,)
        Local sensitivities ``S_i``.
    tolerances : array_like, shape (n,)
        Tolerance half-widths ``t_i``, non-negative.
    nominal : float
        Metric at the nominal design.
    tolerance_sigmas : float
        Standard deviations per half-width (positive).
    result_sigmas : float
        Standard deviations of the metric to add to ``nominal`` (>= 0).

    Returns
    -------
    float

    Reference: Fortini (1967); Montgomery (2013), chapter 8, "Setting
    specification limits on discrete components" (linear combinations).

    Examples
    --------
    >>> round(rss_stack([2.0, -1.0], [3.0, 4.0], nominal=1.0), 4)   # 1 + sqrt(52)
    8.2111
    """
    sensitivities, tolerances = _stack_inputs(sensitivities, tolerances, nominal)
    if not np.isfinite(tolerance_sigmas) or tolerance_sigmas <= 0.0:
        raise ValueError(f"tolerance_sigmas must be positive, got {tolerance_sigmas!r}")
    if not np.isfinite(result_sigmas) or result_sigmas < 0.0:
        raise ValueError(f"result_sigmas must be non-negative, got {result_sigmas!r}")
    metric_std = np.sqrt(np.sum((sensitivities * tolerances / tolerance_sigmas) ** 2))
    return float(nominal + result_sigmas * metric_std)


def _stack_inputs(sensitivities, tolerances, nominal):
    sensitivities = np.asarray(sensitivities, dtype=float)
    tolerances = np.asarray(tolerances, dtype=float)
    if sensitivities.ndim != 1 or sensitivities.size == 0 or not np.all(np.isfinite(sensitivities)):
        raise ValueError(f"sensitivities must be a non-empty 1-D array of finite numbers, got {sensitivities!r}")
    if tolerances.shape != sensitivities.shape:
        raise ValueError(
            f"tolerances must have the shape of sensitivities {sensitivities.shape}, got {tolerances.shape}"
        )
    if not np.all(np.isfinite(tolerances)) or np.any(tolerances < 0.0):
        raise ValueError("tolerances must be finite, non-negative half-widths")
    if np.ndim(nominal) != 0 or not np.isfinite(nominal):
        raise ValueError(f"nominal must be a finite number, got {nominal!r}")
    return sensitivities, tolerances


def binomial_interval(n_success: int, n: int, conf_level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) two-sided interval of a binomial proportion ``n_success / n``.

    Conservative: the coverage is at least ``conf_level`` for every true
    proportion, which matters at 0 or ``n`` successes (a yield of 100 % in
    200 units is still compatible with 1.8 % out of spec at 95 %).

    Reference: Clopper & Pearson (1934), Biometrika 26, 404-413.

    Examples
    --------
    >>> low, high = binomial_interval(0, 200)
    >>> low, round(high, 4)
    (0.0, 0.0183)
    """
    if not (0 <= n_success <= n and n >= 1):
        raise ValueError(f"expected 0 <= n_success <= n and n >= 1, got {n_success}, {n}")
    if not 0.0 < conf_level < 1.0:
        raise ValueError(f"conf_level must lie strictly between 0 and 1, got {conf_level!r}")
    from scipy.stats import beta
    alpha = 1.0 - conf_level
    low = 0.0 if n_success == 0 else float(beta.ppf(alpha / 2, n_success, n - n_success + 1))
    high = 1.0 if n_success == n else float(beta.ppf(1 - alpha / 2, n_success + 1, n - n_success))
    return low, high


def cpk_interval(cpk: float, n: int, conf_level: float = 0.95) -> tuple[float, float]:
    """Approximate interval of an estimated Cpk from ``n`` normal samples:
    ``Cpk -+ z sqrt(1 / (9 n) + Cpk**2 / (2 (n - 1)))`` (Bissell 1990).

    Reference: Bissell (1990), Applied Statistics 39, 331-340.

    Examples
    --------
    >>> [round(v, 3) for v in cpk_interval(1.0, 100)]
    [0.846, 1.154]
    """
    if not np.isfinite(cpk):
        return float(cpk), float(cpk)
    from scipy.stats import norm
    z = float(norm.ppf(0.5 + conf_level / 2))
    half = z * np.sqrt(1.0 / (9.0 * n) + cpk**2 / (2.0 * (n - 1)))
    return float(cpk - half), float(cpk + half)


@dataclass(frozen=True)
class LimitYield:
    """Result of :func:`limit_yield`: the fraction of conforming units with its interval, the
    ppm out of spec with its interval, and Cpk (NaN without limits) with its interval."""

    n: int
    n_out: int
    yield_fraction: float
    yield_low: float
    yield_high: float
    ppm: float
    ppm_low: float
    ppm_high: float
    cpk: float
    cpk_low: float
    cpk_high: float


def limit_yield(samples, lower: float | None = None, upper: float | None = None,
                conf_level: float = 0.95, conforming=None) -> LimitYield:
    """Monte Carlo yield of a metric against ``lower <= metric <= upper`` (either may be None).

    ``Cpk = min(USL - mean, mean - LSL) / (3 std)`` over the sides that are
    set.  ``conforming`` (bool array), if given, replaces the limit test: the
    joint yield of several limits is ``limit_yield(None, conforming=all_ok)``
    (then Cpk is NaN).

    Reference: Montgomery (2013), section 8.3; Clopper & Pearson (1934);
    Bissell (1990).

    Examples
    --------
    >>> y = limit_yield([1.0, 2.0, 3.0, 4.0, 5.0], lower=1.5, upper=4.5)
    >>> y.n_out, y.yield_fraction, round(y.cpk, 4)
    (2, 0.6, 0.3162)
    """
    if conforming is None:
        samples = np.asarray(samples, dtype=float)
        if samples.ndim != 1 or samples.size < 2 or not np.all(np.isfinite(samples)):
            raise ValueError("samples must be a 1-D array of at least 2 finite values")
        if lower is None and upper is None:
            raise ValueError("limit_yield needs a lower or an upper limit")
        conforming = np.ones(samples.size, dtype=bool)
        sides = []
        mean, std = float(samples.mean()), float(samples.std(ddof=1))
        if upper is not None:
            conforming &= samples <= upper
            sides.append(upper - mean)
        if lower is not None:
            conforming &= samples >= lower
            sides.append(mean - lower)
        cpk = min(sides) / (3.0 * std) if std > 0 else (np.inf if min(sides) > 0 else -np.inf)
    else:
        conforming = np.asarray(conforming, dtype=bool)
        cpk = np.nan
    n = int(conforming.size)
    n_in = int(conforming.sum())
    low, high = binomial_interval(n_in, n, conf_level)
    cpk_low, cpk_high = cpk_interval(cpk, n, conf_level) if np.isfinite(cpk) else (cpk, cpk)
    fraction = n_in / n
    return LimitYield(n=n, n_out=n - n_in, yield_fraction=fraction, yield_low=low, yield_high=high,
                      ppm=1e6 * (1 - fraction), ppm_low=1e6 * (1 - high), ppm_high=1e6 * (1 - low),
                      cpk=float(cpk), cpk_low=float(cpk_low), cpk_high=float(cpk_high))
