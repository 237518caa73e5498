"""Plots of a single simulation: TE over one output revolution with its order
spectrum, and the torsional wind-up curve of a load sweep."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .metrics import ARCSEC_PER_RAD  # noqa: E402

__all__ = ["plot_te", "plot_stiffness"]


def plot_te(output_angle_rad, te_rad, path, title: str = "") -> Path:
    """TE (arcsec) against output angle (deg), and the amplitude of each order."""
    te = np.asarray(te_rad) * ARCSEC_PER_RAD
    angle = np.degrees(output_angle_rad)
    spectrum = 2 * np.abs(np.fft.rfft(te) / te.size)
    orders = np.arange(spectrum.size)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), constrained_layout=True)
    ax1.plot(angle, te, lw=0.8)
    ax1.axhline(te.mean(), color="0.5", ls="--", lw=0.8, label=f"mean (wind-up) {te.mean():.3f} arcsec")
    ax1.set_xlabel("output angle (deg)")
    ax1.set_ylabel("TE (arcsec)")
    ax1.set_xlim(0, 360)
    ax1.set_title(title or "Output transmission error over one revolution")
    ax1.legend(loc="best", fontsize=8)
    ax2.stem(orders[1:], spectrum[1:], markerfmt=" ", basefmt=" ")
    ax2.set_yscale("log")
    ax2.set_ylim(bottom=max(spectrum[1:].max() * 1e-6, 1e-12) if spectrum.size > 1 else 1e-12)
    ax2.set_xlabel("order (per output revolution)")
    ax2.set_ylabel("amplitude (arcsec)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_stiffness(load_torque_n_m, wind_up_arcmin, path, catalogue_stiffness=None) -> Path:
    """Wind-up (arcmin) against load torque (N m)."""
    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    ax.plot(wind_up_arcmin, load_torque_n_m, "o-", ms=3)
    ax.set_xlabel("torsional wind-up (arcmin)")
    ax.set_ylabel("load torque (N m)")
    title = "Torsional stiffness, no errors (quasi-static)"
    if catalogue_stiffness is not None:
        title += f"\n50-100 % slope: {catalogue_stiffness:.0f} N m/arcmin"
    ax.set_title(title)
    ax.grid(alpha=0.3)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
