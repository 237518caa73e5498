"""Five-point central differences, with a kink check.

The local sensitivity of a metric ``m`` to a parameter ``x`` (for instance of
the peak-to-peak transmission error to an eccentricity tolerance) is
estimated with the fourth-order central stencil

    m'(x) ~ (-m(x+2h) + 8 m(x+h) - 8 m(x-h) + m(x-2h)) / (12 h),

whose truncation error is -h**4 m'''''(x) / 30: it is exact for polynomials
of degree <= 4.

The metrics of interest are maxima over peaks (``max |TE|``, peak-to-peak),
which are only piecewise smooth: where two peaks swap roles the metric has a
kink and no derivative.  A stencil that straddles such a kink returns a
number that depends on ``h`` instead of converging, so
:func:`derivative_with_kink_check` evaluates the stencil at ``h`` and ``h/2``
and reports whether the two estimates agree.  Because a symmetric stencil is
blind to a kink lying exactly at its centre (it then returns the mean of the
two one-sided slopes at every step size), the check also estimates the jump
in slope from the even part of the samples.

Reference: Fornberg, B. (1988). Generation of finite difference formulas on
arbitrarily spaced grids. Mathematics of Computation 51(184), 699-706;
the error term and Richardson-style comparison of step sizes follow
Press, W. H. et al. (2007). Numerical Recipes, 3rd ed., section 5.7.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = [
    "KinkCheckedDerivative",
    "derivative_with_kink_check",
    "five_point_derivative",
    "five_point_points",
]


def five_point_points(x: float, rel_step: float = 0.05) -> tuple[np.ndarray, float]:
    """Abscissae of the five-point central stencil around ``x``.

    The step is relative, ``h = rel_step * |x|``, so that a tolerance on a
    radius in millimetres and one on a stiffness in N/m are perturbed by the
    same fraction of their nominal value.

    Parameters
    ----------
    x : float
        Point at which the derivative is wanted; must be non-zero (a relative
        step around zero has zero width).
    rel_step : float
        Step as a fraction of ``|x|``; must be positive.

    Returns
    -------
    points : ndarray, shape (4,)
        ``[x - 2h, x - h, x + h, x + 2h]`` (the centre is not needed).
    h : float
        The step.

    Reference: Fornberg (1988), Math. Comp. 51, 699-706.

    Examples
    --------
    >>> points, h = five_point_points(2.0, rel_step=0.05)
    >>> points.tolist(), h
    ([1.8, 1.9, 2.1, 2.2], 0.1)
    """
    x = _finite_scalar(x, "x")
    rel_step = _finite_scalar(rel_step, "rel_step")
    if x == 0.0:
        raise ValueError(
            "x must be non-zero: the step is relative (h = rel_step * |x|), "
            "so it would have zero width at x = 0"
        )
    if rel_step <= 0.0:
        raise ValueError(f"rel_step must be positive, got {rel_step!r}")
    h = rel_step * abs(x)
    points = x + h * np.array([-2.0, -1.0, 1.0, 2.0])
    return points, h


def five_point_derivative(f_m2, f_m1, f_p1, f_p2, h):
    """Fourth-order central difference from the four stencil values.

    Computes ``(-f(x+2h) + 8 f(x+h) - 8 f(x-h) + f(x-2h)) / (12 h)``
    elementwise; all arguments broadcast, so one call differentiates many
    outputs (or many parameters with their own ``h``) at once.

    Parameters
    ----------
    f_m2, f_m1, f_p1, f_p2 : array_like
        ``f(x - 2h)``, ``f(x - h)``, ``f(x + h)``, ``f(x + 2h)``.
    h : array_like
        Step(s); must be positive.

    Returns
    -------
    ndarray or float
        The derivative estimate, with the broadcast shape of the inputs.

    Reference: Fornberg (1988), Math. Comp. 51, 699-706 (coefficients);
    truncation error -h**4 f'''''(x) / 30.

    Examples
    --------
    >>> x, h = 1.0, 0.1
    >>> cube = lambda t: t**3          # derivative 3 x**2, and exact here
    >>> round(float(five_point_derivative(cube(x - 2*h), cube(x - h),
    ...                                   cube(x + h), cube(x + 2*h), h)), 12)
    3.0
    """
    h = np.asarray(h, dtype=float)
    if not np.all(np.isfinite(h)) or np.any(h <= 0.0):
        raise ValueError(f"h must be finite and positive, got {h!r}")
    f_m2, f_m1, f_p1, f_p2 = (np.asarray(f, dtype=float) for f in (f_m2, f_m1, f_p1, f_p2))
    return (-f_p2 + 8.0 * f_p1 - 8.0 * f_m1 + f_m2) / (12.0 * h)


@dataclass(frozen=True)
class KinkCheckedDerivative:
    """Result of :func:`derivative_with_kink_check`.

    Attributes
    ----------
    derivative : float or ndarray
        Five-point estimate with step ``h``; this is the value to report.
    derivative_half : float or ndarray
        The same estimate with step ``h / 2``.
    slope_jump : float or ndarray
        Estimated jump ``m'(x+) - m'(x-)`` of the slope at ``x``; zero up to
        O(h**5) for a smooth function.
    h : float
        The step used for ``derivative``.
    reliable : bool or ndarray of bool
        True when the two estimates agree and no slope jump is seen, i.e. the
        stencil does not straddle a kink.
    """

    derivative: float | np.ndarray
    derivative_half: float | np.ndarray
    slope_jump: float | np.ndarray
    h: float
    reliable: bool | np.ndarray


# Offsets, in units of h, of the seven distinct abscissae: the stencils at h
# (+-1, +-2) and at h/2 (+-1/2, +-1) share x +- h, and the centre is needed
# only for the slope-jump estimate.
_OFFSETS = np.array([-2.0, -1.0, -0.5, 0.0, 0.5, 1.0, 2.0])

# The even part J(k) = (f(x+kh) - 2 f(x) + f(x-kh)) / (k h) is
# Dm + f'' k h + f'''' (k h)**3 / 12 + O(h**5), where Dm is the jump in slope
# at x (zero for a smooth f).  These weights on J(1/2), J(1), J(2) return Dm
# and cancel the k and k**3 terms.
_JUMP_WEIGHTS = np.array([16.0, -10.0, 1.0]) / 7.0


def derivative_with_kink_check(
    func: Callable,
    x: float,
    rel_step: float = 0.05,
    rtol: float = 0.05,
    atol: float = 1e-12,
    vectorized: bool = False,
) -> KinkCheckedDerivative:
    """Five-point derivative of ``func`` at ``x``, flagged if it straddles a kink.

    The stencil is evaluated with ``h = rel_step * |x|`` and with ``h / 2``.
    For a smooth function both estimates converge (their difference is
    O(h**4)); when a kink of the metric lies inside ``[x - 2h, x + 2h]``, as
    happens for a max-over-peaks metric where the dominant peak changes, the
    estimate depends on ``h`` and the two disagree.  A symmetric stencil
    cannot see a kink exactly at ``x`` (both step sizes then return the mean
    of the one-sided slopes), so the slope jump at ``x`` is also estimated
    from the even part of the samples, which needs ``func(x)``.  The result
    is marked reliable when both

    * ``|d_h - d_h/2| <= atol + rtol * max(|d_h|, |d_h/2|)``, and
    * ``|slope_jump| <= atol + rtol * max(|d_h|, |d_h/2|)``.

    The two stencils share ``x +- h``, so the 8 stencil values plus the
    centre need only 7 evaluations of ``func``.

    Parameters
    ----------
    func : callable
        The metric.  With ``vectorized=False`` it is called once per abscissa
        with a float; with ``vectorized=True`` it is called once with an
        array of the 7 abscissae and must return an array whose first axis
        has length 7.  Each value may be a scalar or an array (several
        metrics from one model run), which are differentiated elementwise.
    x : float
        Non-zero point of differentiation.
    rel_step : float
        Relative step, ``h = rel_step * |x|``.
    rtol : float
        Allowed relative disagreement between the two step sizes.
    atol : float
        Absolute floor of the disagreement, in units of the derivative; it
        keeps a derivative that is zero up to round-off from being flagged.
        For a metric with numerical noise ``eps`` (e.g. solver tolerance),
        use ``atol`` of about ``25 * eps / h``: the slope-jump estimate
        amplifies noise roughly that much.

    Returns
    -------
    KinkCheckedDerivative

    Reference: Press, W. H. et al. (2007), Numerical Recipes, 3rd ed.,
    section 5.7 (step-size comparison); Fornberg (1988) for the stencil.

    Examples
    --------
    >>> smooth = derivative_with_kink_check(np.exp, 1.0)
    >>> round(smooth.derivative, 5), smooth.reliable      # d/dx e**x = e
    (2.71828, True)
    >>> peaks = lambda t: max(2.0 * t, 3.0 - t)     # kink at t = 1
    >>> derivative_with_kink_check(peaks, 1.02).reliable
    False
    """
    _, h = five_point_points(x, rel_step)
    x = float(x)
    rtol = _finite_scalar(rtol, "rtol")
    atol = _finite_scalar(atol, "atol")
    if rtol < 0.0:
        raise ValueError(f"rtol must be non-negative, got {rtol!r}")
    if atol < 0.0:
        raise ValueError(f"atol must be non-negative, got {atol!r}")

    abscissae = x + h * _OFFSETS
    if vectorized:
        values = np.asarray(func(abscissae), dtype=float)
        if values.ndim == 0 or values.shape[0] != abscissae.size:
            raise ValueError(
                f"func (vectorized) must return one value per abscissa, i.e. an "
                f"array with first axis of length {abscissae.size}; got shape {values.shape}"
            )
    else:
        values = np.stack([np.asarray(func(float(a)), dtype=float) for a in abscissae])
    bad = ~np.isfinite(values.reshape(abscissae.size, -1)).all(axis=1)
    if bad.any():
        raise ValueError(f"func returned non-finite values at x = {abscissae[bad].tolist()}")

    f_m2, f_m1, f_mh, f_0, f_ph, f_p1, f_p2 = values
    derivative = five_point_derivative(f_m2, f_m1, f_p1, f_p2, h)
    derivative_half = five_point_derivative(f_m1, f_mh, f_ph, f_p1, h / 2.0)

    def even_part(f_minus, f_plus, k):
        return (f_plus - 2.0 * f_0 + f_minus) / (k * h)

    w_half, w_one, w_two = _JUMP_WEIGHTS
    slope_jump = (
        w_half * even_part(f_mh, f_ph, 0.5)
        + w_one * even_part(f_m1, f_p1, 1.0)
        + w_two * even_part(f_m2, f_p2, 2.0)
    )

    allowed = atol + rtol * np.maximum(np.abs(derivative), np.abs(derivative_half))
    reliable = (np.abs(derivative - derivative_half) <= allowed) & (np.abs(slope_jump) <= allowed)

    if np.ndim(derivative) == 0:
        return KinkCheckedDerivative(
            float(derivative), float(derivative_half), float(slope_jump), h, bool(reliable)
        )
    return KinkCheckedDerivative(derivative, derivative_half, slope_jump, h, reliable)


def _finite_scalar(value, name: str) -> float:
    if np.ndim(value) != 0:
        raise ValueError(f"{name} must be a scalar, got an array of shape {np.shape(value)}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return value
