"""Metrics of the output transmission error over one output revolution (docs/model.md, "Metrics").

* ``te_max_abs``: max |TE(t)|, the source's accuracy metric Delta_theta_er.  Under
  load it contains the wind-up, so a constant offset moves it.
* ``te_p2p``: max - min, the catalogue's angular transmission error.
* ``te_mean``: the torsional wind-up.
* ``te_rms``: sqrt(mean(TE^2)), the plain RMS (it includes the mean).
* harmonic amplitudes: |TE_n| of order n per output revolution, from the FFT of
  the uniformly sampled revolution (amplitude of the sinusoid, not half of it).

Each metric is reported in arcsec and in urad: ``te_p2p_arcsec``, ``te_p2p_urad``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ARCSEC_PER_RAD", "ARCMIN_PER_RAD", "URAD_PER_RAD", "te_metrics", "harmonic_amplitudes",
           "leading_orders", "aliased_order", "METRIC_NAMES", "DEFAULT_ORDERS", "PIN_PASSING_ORDER"]

ARCSEC_PER_RAD = 180.0 / np.pi * 3600.0
ARCMIN_PER_RAD = ARCSEC_PER_RAD / 60.0
URAD_PER_RAD = 1e6
METRIC_NAMES = ("te_max_abs", "te_p2p", "te_mean", "te_rms")
# orders per output revolution: carrier, crank (40), its harmonics, eccentric (39), pin passing (40 x 39)
PIN_PASSING_ORDER = 1560
DEFAULT_ORDERS = (1, 2, 3, 39, 40, 78, 80, 120, PIN_PASSING_ORDER)


def _check(te):
    te = np.asarray(te, dtype=float)
    if te.ndim != 1 or te.size < 2:
        raise ValueError(f"te: expected a 1-D array of at least two samples, got shape {te.shape}")
    if not np.all(np.isfinite(te)):
        raise ValueError("te: contains non-finite values")
    return te


def harmonic_amplitudes(te, orders=DEFAULT_ORDERS) -> dict[int, float]:
    """Amplitude (rad) of each order n per revolution of a uniformly sampled revolution.

    >>> theta = 2 * np.pi * np.arange(64) / 64
    >>> round(harmonic_amplitudes(3e-6 * np.sin(2 * theta), [2])[2], 12)
    3e-06
    """
    te = _check(te)
    spectrum = np.fft.rfft(te) / te.size
    out = {}
    for order in orders:
        order = int(order)
        if order < 1:
            raise ValueError(f"orders: expected positive integers, got {order}")
        if order >= spectrum.size:
            out[order] = float("nan")  # not resolved by this sampling
            continue
        factor = 1.0 if (te.size % 2 == 0 and order == te.size // 2) else 2.0
        out[order] = float(factor * abs(spectrum[order]))
    return out


def aliased_order(order: int, samples: int) -> int:
    """The order at which a sinusoid of ``order`` per revolution shows in the spectrum of
    ``samples`` uniform samples per revolution: itself below the Nyquist order
    ``samples / 2``, else folded back below it (sampling cannot tell n from |n - k samples|).

    >>> aliased_order(1560, 1280), aliased_order(120, 1280), aliased_order(1000, 1280)
    (280, 120, 280)
    """
    order, samples = int(order), int(samples)
    if order < 0 or samples < 1:
        raise ValueError(f"aliased_order: expected order >= 0 and samples >= 1, got {order}, {samples}")
    folded = order % samples
    return min(folded, samples - folded)


def leading_orders(te, count: int = 5) -> list[tuple[int, float]]:
    """The ``count`` orders of largest amplitude (order >= 1), as (order, amplitude rad)."""
    te = _check(te)
    amplitudes = 2.0 * np.abs(np.fft.rfft(te) / te.size)
    amplitudes[0] = 0.0
    ranked = np.argsort(-amplitudes, kind="stable")[:count]
    return [(int(n), float(amplitudes[n])) for n in ranked]


def te_metrics(te, orders=DEFAULT_ORDERS) -> dict[str, float]:
    """All TE metrics in arcsec and urad, plus harmonic amplitudes of ``orders``.

    >>> m = te_metrics(np.array([-1e-6, 1e-6]))
    >>> round(m["te_p2p_urad"], 9)
    2.0
    """
    te = _check(te)
    values = {
        "te_max_abs": float(np.max(np.abs(te))),
        "te_p2p": float(np.max(te) - np.min(te)),
        "te_mean": float(np.mean(te)),
        "te_rms": float(np.sqrt(np.mean(te**2))),
    }
    out = {}
    for name, value in values.items():
        out[f"{name}_arcsec"] = value * ARCSEC_PER_RAD
        out[f"{name}_urad"] = value * URAD_PER_RAD
    for order, amplitude in harmonic_amplitudes(te, orders).items():
        out[f"te_order_{order}_arcsec"] = amplitude * ARCSEC_PER_RAD
        out[f"te_order_{order}_urad"] = amplitude * URAD_PER_RAD
    return out
