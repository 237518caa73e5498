"""Tables and plots of one simulation (what ``rvmodel simulate`` and
``rvmodel stiffness`` write), through :mod:`rvmodel.io.tables`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from rvmodel.metrics import ARCSEC_PER_RAD, URAD_PER_RAD, te_metrics, DEFAULT_ORDERS, METRIC_NAMES
from rvmodel.io.plotting import plot_te, plot_stiffness, plot_torsion
from rvmodel.study.torsion import FIGURE_NAMES, FRICTION_NOTE, LOST_MOTION_FRACTION, branch_labels, torsion_figures
from rvmodel.io.tables import write_table, scenario_hash

__all__ = ["TE_SCHEMA", "METRICS_SCHEMA", "STIFFNESS_SCHEMA", "TORSION_SCHEMA", "TORSION_METRICS_SCHEMA",
           "write_simulation", "write_stiffness", "write_torsion"]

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


TORSION_SCHEMA = pa.schema([
    ("output_angle_deg", pa.float64()),
    ("point", pa.int64()),
    ("torque_n_m", pa.float64()),
    ("twist_arcsec", pa.float64()),
    ("branch", pa.string()),
])

TORSION_METRICS_SCHEMA = pa.schema(
    [(name, pa.float64()) for name in FIGURE_NAMES]
    + [("rated_torque_n_m", pa.float64()), ("torque_points", pa.int64()), ("output_angles", pa.int64())]
    + [(name, pa.float64()) for name in ("lost_motion_min_arcmin", "lost_motion_max_arcmin",
                                          "torsional_rigidity_min_n_m_per_arcmin",
                                          "torsional_rigidity_max_n_m_per_arcmin")])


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


def write_torsion(result, rated_torque: float, out_dir, config: dict) -> tuple[dict[str, float], dict[str, Path]]:
    """torsion.parquet (every point of every curve), metrics.parquet (one row) and
    torsion.png of a torsion test (:func:`rvmodel.solvers.torsion.solve_torsion`).

    The row's figures are those of the curve averaged over the output angles (the curve
    itself at one angle); ``*_min_*``, ``*_max_*`` their range over the angles.  Returns
    (the row, the paths)."""
    out_dir = Path(out_dir)
    torque = result.torque
    labels = branch_labels(torque)
    angles_deg = np.degrees(result.output_angle)
    table = pd.DataFrame({
        "output_angle_deg": np.repeat(angles_deg, torque.size),
        "point": np.tile(np.arange(torque.size, dtype=np.int64), angles_deg.size),
        "torque_n_m": np.tile(torque, angles_deg.size),
        "twist_arcsec": result.twist.ravel() * ARCSEC_PER_RAD,
        "branch": np.tile(labels, angles_deg.size),
    })
    row = torsion_figures(torque, result.mean_twist, rated_torque)
    per_angle = [torsion_figures(torque, twist, rated_torque) for twist in result.twist]
    row.update(rated_torque_n_m=float(rated_torque), torque_points=int(torque.size),
               output_angles=int(angles_deg.size))
    for name, short in (("lost_motion_arcmin", "lost_motion"),
                        ("torsional_rigidity_n_m_per_arcmin", "torsional_rigidity")):
        unit = name[len(short):]
        values = [figures[name] for figures in per_angle]
        row[f"{short}_min{unit}"], row[f"{short}_max{unit}"] = float(min(values)), float(max(values))
    meta = {**_metadata(config), "rvmodel.friction": FRICTION_NOTE,
            "rvmodel.torsion_definitions": {
                "lost_motion_arcmin": f"twist between the mid-line at +{LOST_MOTION_FRACTION:.0%} and "
                                      f"-{LOST_MOTION_FRACTION:.0%} of the rated torque",
                "torsional_rigidity_n_m_per_arcmin": "(T_r / 2) / (twist(100 %) - twist(50 %)) on the mid-line",
                "hysteresis_loss_arcmin": "width of the curve at zero torque"}}
    paths = {
        "torsion": write_table(table, out_dir / "torsion.parquet", TORSION_SCHEMA, meta),
        "metrics": write_table(pd.DataFrame([row]), out_dir / "metrics.parquet", TORSION_METRICS_SCHEMA, meta),
        "plot": plot_torsion(torque, result.mean_twist, rated_torque, row, out_dir / "torsion.png",
                             angles_deg=angles_deg),
    }
    return row, paths
