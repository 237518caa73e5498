"""Torsional stiffness of the ideal reducer from a quasi-static load sweep."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from rvmodel.reducer.errors import ErrorSet
from rvmodel.metrics import ARCSEC_PER_RAD
from rvmodel.reducer.parameters import OperatingPoint, ReducerParameters
from rvmodel.simulation import simulate

__all__ = ["load_sweep", "catalogue_stiffness"]


def load_sweep(parameters: ReducerParameters | None = None, operating: OperatingPoint | None = None,
               fractions=np.linspace(0.0, 1.0, 11), errors: ErrorSet | None = None,
               steps_per_crank_rev: int = 16) -> pd.DataFrame:
    """Mean TE (the wind-up) at each fraction of the operating point's load torque.

    Returns columns load_torque_n_m, wind_up_arcsec, wind_up_arcmin,
    secant_stiffness_n_m_per_arcmin (T / wind-up; NaN at zero load).
    """
    operating = operating or OperatingPoint()
    fractions = np.asarray(fractions, dtype=float)
    if fractions.ndim != 1 or fractions.size < 2 or np.any(fractions < 0):
        raise ValueError("fractions: expected at least two non-negative load fractions")
    rows = []
    for fraction in fractions:
        point = replace(operating, load_torque=operating.load_torque * fraction)
        te = simulate(errors, parameters, point, "quasistatic", steps_per_crank_rev=steps_per_crank_rev).te
        # the carrier lags the load: wind-up is minus the mean TE, of the load's sign
        wind_up = -float(np.mean(te)) * ARCSEC_PER_RAD
        rows.append((point.load_torque, wind_up))
    table = pd.DataFrame(rows, columns=["load_torque_n_m", "wind_up_arcsec"])
    table["wind_up_arcmin"] = table["wind_up_arcsec"] / 60.0
    with np.errstate(divide="ignore", invalid="ignore"):
        table["secant_stiffness_n_m_per_arcmin"] = np.where(
            table["load_torque_n_m"] != 0, table["load_torque_n_m"] / table["wind_up_arcmin"], np.nan)
    return table


def catalogue_stiffness(table: pd.DataFrame, rated_torque: float) -> float:
    """The catalogue's torsional rigidity: slope between 50 % and 100 % of the rated
    torque, (T_R / 2) / (theta(T_R) - theta(T_R / 2)), in N m/arcmin (interpolated).
    A sweep to a negative load gives the slope of its magnitudes."""
    torque = np.abs(table["load_torque_n_m"].to_numpy())
    wind_up = np.abs(table["wind_up_arcmin"].to_numpy())
    rated_torque = abs(rated_torque)
    if rated_torque <= 0 or torque.max() < rated_torque * (1 - 1e-12):
        raise ValueError("catalogue_stiffness: the sweep must reach the rated torque")
    full = np.interp(rated_torque, torque, wind_up)
    half = np.interp(rated_torque / 2, torque, wind_up)
    return float((rated_torque / 2) / (full - half))
