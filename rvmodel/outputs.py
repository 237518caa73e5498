"""Tables and plots of one simulation (what ``rvmodel simulate`` and
``rvmodel stiffness`` write), through :mod:`rvmodel.tables`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from .metrics import ARCSEC_PER_RAD, URAD_PER_RAD, te_metrics, DEFAULT_ORDERS, METRIC_NAMES
from .plotting import plot_te, plot_stiffness
from .tables import write_table, scenario_hash

__all__ = ["TE_SCHEMA", "METRICS_SCHEMA", "STIFFNESS_SCHEMA", "write_simulation", "write_stiffness"]

TE_SCHEMA = pa.schema([
    ("step", pa.int64()),
    ("output_angle_deg", pa.float64()),
    ("time_s", pa.float64()),
    ("te_arcsec", pa.float64()),
    ("te_urad", pa.float64()),
    ("input_torque_n_m", pa.float64()),
    ("newton_iterations", pa.int64()),
])

METRICS_SCHEMA = pa.schema(
    [("solver", pa.string()), ("steps_per_crank_rev", pa.int64()), ("time_steps_per_crank_rev", pa.int64()),
     ("load_torque_n_m", pa.float64()),
     ("output_speed_rpm", pa.float64())]
    + [(f"{name}_{unit}", pa.float64()) for name in METRIC_NAMES for unit in ("arcsec", "urad")]
    + [(f"te_order_{order}_{unit}", pa.float64()) for order in DEFAULT_ORDERS for unit in ("arcsec", "urad")]
    + [("newton_iterations_max", pa.int64())])

STIFFNESS_SCHEMA = pa.schema([
    ("load_torque_n_m", pa.float64()),
    ("wind_up_arcsec", pa.float64()),
    ("wind_up_arcmin", pa.float64()),
    ("secant_stiffness_n_m_per_arcmin", pa.float64()),
])


def _metadata(config: dict) -> dict:
    return {"rvmodel.config": config, "rvmodel.scenario_hash": scenario_hash(config)}


def write_simulation(result, out_dir, config: dict) -> dict[str, Path]:
    """te.parquet (TE(t)), metrics.parquet (one row), te.png; returns the paths."""
    out_dir = Path(out_dir)
    te = result.te
    table = pd.DataFrame({
        "step": np.arange(te.size, dtype=np.int64),
        "output_angle_deg": np.degrees(result.output_angle),
        "time_s": result.time,
        "te_arcsec": te * ARCSEC_PER_RAD,
        "te_urad": te * URAD_PER_RAD,
        "input_torque_n_m": result.input_torque(),
        "newton_iterations": result.newton_iterations.astype(np.int64),
    })
    metrics = te_metrics(te)
    operating = result.model.operating
    row = {"solver": result.solver, "steps_per_crank_rev": int(result.steps_per_crank_rev),
           "time_steps_per_crank_rev": result.time_steps_per_crank_rev,
           "load_torque_n_m": operating.load_torque, "output_speed_rpm": operating.output_speed_rpm,
           **metrics, "newton_iterations_max": int(result.max_newton_iterations)}
    meta = _metadata(config)
    paths = {
        "te": write_table(table, out_dir / "te.parquet", TE_SCHEMA, meta),
        "metrics": write_table(pd.DataFrame([row]), out_dir / "metrics.parquet", METRICS_SCHEMA, meta),
        "plot": plot_te(result.output_angle, te, out_dir / "te.png",
                        title=f"TE, {result.solver} solver, {operating.load_torque:g} N m, "
                              f"{operating.output_speed_rpm:g} rpm"),
    }
    return paths


def write_stiffness(table: pd.DataFrame, out_dir, config: dict, catalogue_value: float) -> dict[str, Path]:
    out_dir = Path(out_dir)
    meta = {**_metadata(config), "rvmodel.catalogue_stiffness_n_m_per_arcmin": catalogue_value}
    return {
        "table": write_table(table, out_dir / "stiffness.parquet", STIFFNESS_SCHEMA, meta),
        "plot": plot_stiffness(table["load_torque_n_m"], table["wind_up_arcmin"], out_dir / "stiffness.png",
                               catalogue_value),
    }
