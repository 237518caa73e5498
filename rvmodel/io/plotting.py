"""Plots of a single simulation: TE over one output revolution with its order
spectrum, and the torsional wind-up curve of a load sweep."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rvmodel.metrics import ARCSEC_PER_RAD, PIN_PASSING_ORDER, aliased_order  # noqa: E402
from rvmodel.io.tables import atomic_write  # noqa: E402

__all__ = ["plot_te", "plot_stiffness", "plot_torsion"]


def _save(fig, path) -> Path:
    """The figure as a PNG at ``path``, written atomically (never a truncated file)."""
    path = Path(path)
    try:
        atomic_write(path, lambda sink: fig.savefig(sink, format="png", dpi=120))
    finally:
        plt.close(fig)
    return path


def plot_te(output_angle_rad, te_rad, path, title: str = "") -> Path:
    """TE (arcsec) against output angle (deg), and the amplitude of each order the
    sampling resolves.

    N uniform samples per output revolution resolve the orders below N / 2 (the
    Nyquist order); an order above it shows folded back below it
    (:func:`rvmodel.metrics.aliased_order`).  The spectrum is drawn up to N / 2
    only, and where a harmonic of the pin-passing order (1,560 per output
    revolution) is not resolved, the order it would alias to is marked with a
    dashed line and named in the legend: at the single run's default grid (32 steps
    per crank revolution, N = 1,280) the pin-passing order shows as order 280.
    The grid is kept and the plot says so, rather than the default grid made fine
    enough for the pin-passing order (N > 3,120: 79 steps per crank revolution,
    2.5 times the cost of a run whose TE metrics are converged from 16-32 steps);
    ``rvmodel simulate --steps 80`` resolves it.

    >>> theta = 2 * np.pi * np.arange(1280) / 1280
    >>> plot_te(theta, 1e-6 * np.sin(40 * theta), "/tmp/te_example.png").name
    'te_example.png'
    """
    angle = np.degrees(np.mod(output_angle_rad, 2 * np.pi))
    order = np.argsort(angle, kind="stable")  # a run at negative speed records decreasing angles
    te, angle = np.asarray(te_rad)[order] * ARCSEC_PER_RAD, angle[order]
    samples = te.size
    spectrum = 2 * np.abs(np.fft.rfft(te) / samples)
    nyquist = samples / 2
    orders = np.arange(spectrum.size)
    resolved = (orders >= 1) & (orders < nyquist)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), constrained_layout=True)
    ax1.plot(angle, te, lw=0.8)
    ax1.axhline(te.mean(), color="0.5", ls="--", lw=0.8, label=f"mean (wind-up) {te.mean():.3f} arcsec")
    ax1.set_xlabel("output angle (deg)")
    ax1.set_ylabel("TE (arcsec)")
    ax1.set_xlim(0, 360)
    ax1.set_title(title or "Output transmission error over one revolution")
    ax1.legend(loc="best", fontsize=8)
    if resolved.any():
        ax2.stem(orders[resolved], spectrum[resolved], markerfmt=" ", basefmt=" ")
        ax2.set_yscale("log")
        ax2.set_ylim(bottom=max(spectrum[resolved].max() * 1e-6, 1e-12))
    for harmonic in (1, 2, 3):
        order = harmonic * PIN_PASSING_ORDER
        if order >= nyquist:
            alias = aliased_order(order, samples)
            ax2.axvline(alias, color="tab:red", ls="--", lw=0.8,
                        label=f"order {order:,} (pin passing{'' if harmonic == 1 else f' x {harmonic}'}): "
                              f"not resolved, shows as {alias}")
    ax2.set_xlim(0, nyquist)
    ax2.set_xlabel("order (per output revolution)")
    ax2.set_ylabel("amplitude (arcsec)")
    ax2.set_title(f"Orders below {nyquist:,.0f}, the ones {samples:,} samples per revolution resolve; "
                  "higher orders fold back below it", fontsize=9)
    if ax2.get_legend_handles_labels()[0]:
        ax2.legend(loc="upper right", fontsize=7)
    return _save(fig, path)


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
    return _save(fig, path)


def plot_torsion(torque_n_m, twist_rad, rated_torque, figures, path, angles_deg=None) -> Path:
    """The torsion test's hysteresis curve, twist (arcmin) against torque (N m), with the
    catalogue's construction drawn on it: the mid-points at +-3 % of the rated torque and
    the lost motion between them, the 50-100 % chord of the rigidity, the width at zero
    torque (``figures``: :func:`rvmodel.study.torsion.torsion_figures`)."""
    from rvmodel.study.torsion import LOST_MOTION_FRACTION, branch_labels, mid_line_twist

    torque = np.asarray(torque_n_m, float)
    twist = np.asarray(twist_rad, float) * ARCSEC_PER_RAD / 60.0
    labels = np.array(branch_labels(torque))
    fig, ax = plt.subplots(figsize=(7.5, 5.2), constrained_layout=True)
    styles = {"initial": ("0.6", ":"), "unloading": ("C0", "-"), "loading": ("C1", "--")}
    for branch, (colour, line) in styles.items():
        where = np.nonzero(labels == branch)[0]
        if where.size:
            span = np.arange(max(where[0] - 1, 0), where[-1] + 1)  # from the turning point before it
            ax.plot(torque[span], twist[span], color=colour, ls=line, lw=1.2, marker="o", ms=2.5, label=branch)
    small = LOST_MOTION_FRACTION * rated_torque
    plus, minus = mid_line_twist(torque, twist, [small, -small])
    ax.plot([small, -small], [plus, minus], "kD", ms=5)
    ax.annotate("", xy=(0, plus), xytext=(0, minus), arrowprops=dict(arrowstyle="<->", color="k", lw=1))
    ax.text(0.04 * rated_torque, 0.5 * (plus + minus),
            f"lost motion {figures['lost_motion_arcmin']:.3g} arcmin\n(mid-line at +-{LOST_MOTION_FRACTION:.0%} T_r)",
            fontsize=8, va="center")
    full, half = mid_line_twist(torque, twist, [rated_torque, 0.5 * rated_torque])
    ax.plot([0.5 * rated_torque, rated_torque], [half, full], "r-", lw=2.2, alpha=0.6,
            label=f"50-100 % chord: {figures['torsional_rigidity_n_m_per_arcmin']:.0f} N m/arcmin")
    ax.axvline(0, color="0.7", lw=0.6)
    ax.axhline(0, color="0.7", lw=0.6)
    ax.set_xlabel("output torque, input locked (N m)")
    ax.set_ylabel("twist (arcmin)")
    where = "" if angles_deg is None or len(angles_deg) != 1 else f" at output angle {angles_deg[0]:g} deg"
    if angles_deg is not None and len(angles_deg) > 1:
        where = f", mean over {len(angles_deg)} output angles"
    ax.set_title(f"Torsion test{where}\nhysteresis loss {figures['hysteresis_loss_arcmin']:.3g} arcmin "
                 "(no friction: the branches coincide)", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)
