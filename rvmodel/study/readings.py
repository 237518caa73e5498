"""The source study's open readings side by side: its sensitivity study under each reading.

The source leaves three things open that move its sensitivities (docs/model.md,
"The source study's open readings"):

* ``cam_phases``: which cams its two disc-1 cam phases belong to
  (:data:`~rvmodel.study.catalogue.CAM_PHASE_READINGS`);
* ``clearance_shape``: its clearances written +-delta on each axis (``per_axis``)
  or a circular dead zone (``circular``, the physics);
* ``palmgren_reading``: its k = C P^0.1 as the secant (``secant``) or the slope
  (``slope``, 0.9 C).

A fourth, the unit of its sensitivities (written urad/um, of a size that matches
arcsec/um of max |TE|), is not a model option: every sensitivity is given in both
units, for both metrics, and the comparison with a stated value looks at all four.

:func:`reproduction_table` runs the scenario's local study (its error types, each in
its pattern, at one magnitude) under every combination of the three readings;
:func:`closest_readings` finds, per error type the source states a sensitivity for,
the reading and quantity that come closest to it.

Example
-------
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "solver": {"steps_per_crank_rev": 8},
...     "error_types": {"cam_eccentricity": EXAMPLE_SCENARIO["error_types"]["cam_eccentricity"]}})
>>> table = reproduction_table(scenario, magnitude_um=5.0)
>>> len(table), sorted(set(table["palmgren_reading"]))
(8, ['secant', 'slope'])
>>> closest_readings(table)["error_type"].tolist()
['cam_eccentricity']
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from rvmodel.reducer.elements import CLEARANCE_SHAPES
from rvmodel.reducer.parameters import PALMGREN_READINGS
from rvmodel.study.catalogue import CAM_PHASE_READINGS, DEFAULT_CAM_PHASE_READING, ERROR_TYPES
from rvmodel.study.local import local_sensitivity
from rvmodel.study.scenario import DEFAULT_READINGS

__all__ = ["READING_CHOICES", "SOURCE_STATED_SENSITIVITY", "SENSITIVITY_COLUMNS", "READINGS_COLUMNS",
           "CLOSEST_COLUMNS", "reading_combinations", "reproduction_table", "closest_readings",
           "reproduction_markdown"]

#: The choices of each reading, the default first.
READING_CHOICES = {
    "cam_phases": tuple(CAM_PHASE_READINGS),
    "clearance_shape": tuple(CLEARANCE_SHAPES),
    "palmgren_reading": tuple(PALMGREN_READINGS),
}

#: The sensitivities the source states, as printed (its unit written urad/um), per error
#: type: only those restated in this repository's model description.
SOURCE_STATED_SENSITIVITY = {"cam_eccentricity": 2.867}

SENSITIVITY_COLUMNS = ["s_te_max_abs_arcsec_per_um", "s_te_max_abs_urad_per_um", "s_te_p2p_arcsec_per_um",
                       "s_te_p2p_urad_per_um"]
READINGS_COLUMNS = ["error_type", "cam_phases", "clearance_shape", "palmgren_reading", "default_reading",
                    "magnitude_um", *SENSITIVITY_COLUMNS, "reliable_te_max_abs", "reliable_te_p2p",
                    "source_stated_per_um"]
CLOSEST_COLUMNS = ["error_type", "source_stated_per_um", "cam_phases", "clearance_shape", "palmgren_reading",
                   "quantity", "value_per_um", "relative_difference", "default_reading_value_per_um"]


def reading_combinations() -> list[dict]:
    """Every combination of :data:`READING_CHOICES`, the default (:data:`DEFAULT_READINGS`) first."""
    names = list(READING_CHOICES)
    return [dict(zip(names, values)) for values in itertools.product(*READING_CHOICES.values())]


def reproduction_table(scenario, magnitude_um: float = 5.0, stated: dict | None = None, n_jobs: int = 1,
                       progress: bool = False) -> pd.DataFrame:
    """Five-point sensitivities of every error type of ``scenario`` (each in its pattern,
    alone) at ``magnitude_um``, under every reading of :func:`reading_combinations`: one
    row per (error type, reading), columns :data:`READINGS_COLUMNS`.  ``stated`` (default
    :data:`SOURCE_STATED_SENSITIVITY`) fills ``source_stated_per_um`` (NaN where the source
    states none)."""
    stated = SOURCE_STATED_SENSITIVITY if stated is None else stated
    local = {**scenario.local.to_dict(), "magnitudes_um": [float(magnitude_um)], "nominal": False}
    frames = []
    for readings in reading_combinations():
        # the missing cam phase is the default reading's own: the others fill theirs
        missing = scenario.cam_missing_phase_deg if readings["cam_phases"] == DEFAULT_CAM_PHASE_READING else 0.0
        table = local_sensitivity(scenario.replaced(readings=readings, local=local, cam_missing_phase_deg=missing),
                                  n_jobs=n_jobs, progress=progress)
        for key, value in readings.items():
            table[key] = value
        table["default_reading"] = readings == DEFAULT_READINGS
        frames.append(table)
    table = pd.concat(frames, ignore_index=True)
    table["source_stated_per_um"] = [float(stated.get(t, np.nan)) for t in table["error_type"]]
    order = {t: k for k, t in enumerate(ERROR_TYPES)}
    table = table.sort_values("error_type", key=lambda s: s.map(order), kind="stable")
    return table[READINGS_COLUMNS].reset_index(drop=True)


def closest_readings(table: pd.DataFrame) -> pd.DataFrame:
    """Per error type with a stated value, the reading and quantity (metric and unit of
    :data:`SENSITIVITY_COLUMNS`) whose sensitivity comes closest to it, relatively; one row
    each, columns :data:`CLOSEST_COLUMNS`."""
    rows = []
    for error_type, group in table.groupby("error_type", sort=False):
        stated = float(group["source_stated_per_um"].iloc[0])
        if not np.isfinite(stated):
            continue
        values = group[SENSITIVITY_COLUMNS].to_numpy()
        misfit = np.abs(np.abs(values) - abs(stated)) / abs(stated)
        r, c = np.unravel_index(np.argmin(misfit), misfit.shape)
        best = group.iloc[r]
        default = group[group["default_reading"]].iloc[0]
        rows.append({"error_type": error_type, "source_stated_per_um": stated,
                     **{key: best[key] for key in READING_CHOICES}, "quantity": SENSITIVITY_COLUMNS[c],
                     "value_per_um": float(values[r, c]), "relative_difference": float(misfit[r, c]),
                     "default_reading_value_per_um": float(default[SENSITIVITY_COLUMNS[c]])})
    return pd.DataFrame(rows, columns=CLOSEST_COLUMNS)


def reproduction_markdown(table: pd.DataFrame, closest: pd.DataFrame) -> str:
    """The table as a page: one row per error type, the sensitivity of max |TE| and of the
    peak-to-peak (arcsec/um; urad/um is 4.848 times it) under each reading, and the
    reading that comes closest to the source's stated value."""
    combos = reading_combinations()
    label = lambda r: "/".join(str(r[k]) for k in READING_CHOICES)
    header = ["error type", "source states"] + [f"{label(r)}" for r in combos] + ["closest"]
    lines = ["# The source study under each of its open readings", "",
             f"Sensitivity of max |TE| and of the peak-to-peak (arcsec/um, as `max|TE| / p2p`) at "
             f"{float(table['magnitude_um'].iloc[0]):g} um, each error type alone in its pattern. Readings are "
             "cam_phases/clearance_shape/palmgren_reading; the first column is the default. The source states "
             "its sensitivities in urad/um; the closest column compares all four quantities (both metrics, "
             "both units) with the stated value.", "",
             "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for error_type, group in table.groupby("error_type", sort=False):
        stated = group["source_stated_per_um"].iloc[0]
        cells = [error_type, "" if not np.isfinite(stated) else f"{stated:g}"]
        for readings in combos:
            row = group[np.logical_and.reduce([group[k] == v for k, v in readings.items()])].iloc[0]
            cells.append(f"{row['s_te_max_abs_arcsec_per_um']:.3f} / {row['s_te_p2p_arcsec_per_um']:.3f}")
        match = closest[closest["error_type"] == error_type]
        if len(match):
            m = match.iloc[0]
            cells.append(f"{label(m)}, {m['quantity']} = {m['value_per_um']:.3f} ({100 * m['relative_difference']:.0f} %)")
        else:
            cells.append("")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
