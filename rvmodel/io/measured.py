"""Measured parts: CMM tables in, the error set of an assembled unit out.

A shop measures its parts one by one; each part has an id and one table per
part kind holds the measurements (CSV or Parquet, units in the column names).
An assembly table says which part ids form a unit.  :func:`read_measurements`
reads and validates a directory of such tables completely before any model
run, and :func:`unit_error_set` builds the :class:`~rvmodel.reducer.errors.ErrorSet`
of one unit through :meth:`ErrorSet.from_dict`, so every convention of
:mod:`rvmodel.reducer.errors` applies unchanged.  docs/measured.md documents the
schema, the part frames and the mapping onto the error set.

Tables (``<name>.csv`` or ``<name>.parquet`` in the directory):

==================  =========================================================
``housings``        40 rows per housing, one per pin: pin-groove radial and
                    (cumulative) pitch deviation, radius deviation of the pin in it
``discs``           one row per disc: the position it is made for (1, 2) and its
                    three crank-bore centre deviations, x/y in the disc frame
``disc_teeth``      39 rows per disc: profile (radial) and pitch deviation per
                    tooth space, or instead
``disc_harmonics``  rows of (quantity, order, amplitude, phase) per disc
``crank_shafts``    one row per shaft: its two cams' eccentricity errors and phases
``carriers``        one row per carrier: its three crank-hole centre deviations,
                    x/y in the carrier frame, and its assembly offset
``bearings``        one row per bearing set: the ten bearing clearances of a unit
``pin_groups``      optional: pin-diameter groups (radius deviation, sets in stock)
``assembly``        one row per unit: the ids of its parts
==================  =========================================================

Any input error raises :class:`MeasurementError` (a ValueError) naming the
file, row and column, e.g.
``housings.csv, row 7 (line 8), column pitch_deviation_um: expected a finite number, got 'x'``.

Example
-------
>>> import tempfile, pathlib
>>> from rvmodel.reducer.errors import ErrorSet
>>> with tempfile.TemporaryDirectory() as tmp:
...     paths = write_measurements(unit_part_tables(ErrorSet.from_dict(
...         {"carrier_hole": {"magnitude_um": [3, 0, 0], "phase_deg": 90}}), "U1"), tmp)
...     measurements = read_measurements(tmp)
...     errors = unit_error_set(measurements, "U1")
>>> round(float(errors.carrier_hole[0]) * 1e6, 6), round(float(np.degrees(errors.carrier_hole_phase[0])), 6)
(3.0, 90.0)
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
import pandas as pd

from rvmodel.reducer.errors import DISC_TOOTH_SPACE_OFFSET, N_PROFILE_ORDERS, ErrorSet
from rvmodel.reducer.geometry import RVGeometry
from rvmodel.io.tables import UNITS, atomic_write, column_unit

__all__ = ["MeasurementError", "TABLES", "Measurements", "read_measurements", "assembled_errors",
           "unit_errors", "unit_error_set", "unit_part_tables", "write_measurements", "ASSEMBLY_PARTS",
           "units_table", "units_schema", "check_assembly"]

N_PINS, N_TEETH, N_CRANKS, N_DISCS = 40, 39, 3, 2
#: Crank positions phi_i on the carrier and eccentric phases psi_j (the model's geometry).
CRANK_ANGLES = RVGeometry().planet_angles
DISC_PHASES = RVGeometry().disc_phases


class MeasurementError(ValueError):
    """A measurement table that cannot be used; the message names file, row and column."""


@dataclass(frozen=True)
class TableSpec:
    """One table: its id column, the column that numbers a part's rows (None: one row per
    part, or free rows), and every column with its kind:

    'id' a non-empty string, 'id?' a string that may be empty, 'int' an integer,
    'num' a finite number, 'nonneg' a finite number >= 0, 'quantity' 'profile' or 'pitch'."""

    name: str
    id_column: str
    columns: dict
    index_column: str | None = None
    index_count: int | None = None
    one_row_per_part: bool = False
    optional_columns: tuple = ()


def _bore_columns(prefix):
    return {f"{prefix}{i}_{axis}_um": "num" for i in range(1, N_CRANKS + 1) for axis in "xy"}


TABLES: dict[str, TableSpec] = {spec.name: spec for spec in [
    TableSpec("housings", "housing_id",
              {"housing_id": "id", "pin": "int", "radial_deviation_um": "num", "pitch_deviation_um": "num",
               "pin_radius_deviation_um": "num"}, index_column="pin", index_count=N_PINS),
    TableSpec("discs", "disc_id", {"disc_id": "id", "position": "int", **_bore_columns("bore")},
              one_row_per_part=True),
    TableSpec("disc_teeth", "disc_id",
              {"disc_id": "id", "tooth": "int", "profile_deviation_um": "num", "pitch_deviation_um": "num"},
              index_column="tooth", index_count=N_TEETH),
    TableSpec("disc_harmonics", "disc_id",
              {"disc_id": "id", "quantity": "quantity", "order": "int", "amplitude_um": "nonneg",
               "phase_deg": "num"}),
    TableSpec("crank_shafts", "crank_shaft_id",
              {"crank_shaft_id": "id", "cam1_error_um": "nonneg", "cam1_phase_deg": "num",
               "cam2_error_um": "nonneg", "cam2_phase_deg": "num"}, one_row_per_part=True),
    TableSpec("carriers", "carrier_id",
              {"carrier_id": "id", **_bore_columns("hole"), "offset_x_um": "num", "offset_y_um": "num"},
              one_row_per_part=True),
    TableSpec("bearings", "bearing_set_id",
              {"bearing_set_id": "id",
               **{f"cam_bore_clearance_disc{j}_crank{i}_um": "nonneg"
                  for j in range(1, N_DISCS + 1) for i in range(1, N_CRANKS + 1)},
               **{f"crank_hole_clearance_crank{i}_um": "nonneg" for i in range(1, N_CRANKS + 1)},
               "carrier_clearance_um": "nonneg"}, one_row_per_part=True),
    TableSpec("pin_groups", "pin_group_id",
              {"pin_group_id": "id", "pin_radius_deviation_um": "num", "sets": "int"}, one_row_per_part=True),
    TableSpec("assembly", "unit_id",
              {"unit_id": "id", "housing_id": "id", "pin_group_id": "id?", "disc1_id": "id", "disc2_id": "id",
               "crank_shaft1_id": "id", "crank_shaft2_id": "id", "crank_shaft3_id": "id", "carrier_id": "id",
               "bearing_set_id": "id"}, one_row_per_part=True, optional_columns=("pin_group_id",)),
]}
REQUIRED_TABLES = ("housings", "discs", "crank_shafts", "carriers", "bearings", "assembly")

#: Assembly column -> the table whose id it names.
ASSEMBLY_PARTS = {"housing_id": "housings", "pin_group_id": "pin_groups", "disc1_id": "discs",
                  "disc2_id": "discs", "crank_shaft1_id": "crank_shafts", "crank_shaft2_id": "crank_shafts",
                  "crank_shaft3_id": "crank_shafts", "carrier_id": "carriers", "bearing_set_id": "bearings"}


# -- reading ---------------------------------------------------------------------------

@dataclass
class _Source:
    """Where a table came from, for messages: 'discs.csv, row 3 (line 4)'."""

    file: str
    csv: bool

    def at(self, row: int, column: str | None = None) -> str:
        where = f"{self.file}, row {row + 1}" + (f" (line {row + 2})" if self.csv else "")
        return where + (f", column {column}" if column else "")


@dataclass
class Measurements:
    """The validated tables of a directory: ``tables[name]`` a DataFrame with typed columns
    (ids str, integers int, numbers float, um and deg as in the file), and the file of
    each for messages.  Build it with :func:`read_measurements`."""

    directory: Path
    tables: dict
    sources: dict

    def rows(self, name: str, part_id: str) -> pd.DataFrame:
        """The rows of part ``part_id`` in table ``name`` (empty if it has none there)."""
        cache = self.__dict__.setdefault("_rows", {})
        if name not in cache:
            table = self.tables[name]
            cache[name] = dict(iter(table.groupby(TABLES[name].id_column, sort=False)))
        return cache[name].get(part_id, self.tables[name].iloc[:0])

    def ids(self, name: str) -> list[str]:
        """The part ids of table ``name`` in file order (each once)."""
        if name not in self.tables:
            return []
        return list(dict.fromkeys(self.tables[name][TABLES[name].id_column]))

    @property
    def units(self) -> list[str]:
        return list(self.tables["assembly"]["unit_id"])

    def unit_row(self, unit_id: str) -> dict:
        rows = self.rows("assembly", unit_id)
        if rows.empty:
            raise MeasurementError(f"{self.sources['assembly'].file}: no unit {unit_id!r}; "
                                   f"units are {self.units[:10]}{' ...' if len(self.units) > 10 else ''}")
        return rows.iloc[0].to_dict()


def _find_file(directory: Path, name: str) -> Path | None:
    found = [directory / f"{name}.{ext}" for ext in ("csv", "parquet") if (directory / f"{name}.{ext}").is_file()]
    if len(found) > 1:
        raise MeasurementError(f"{directory}: both {name}.csv and {name}.parquet exist; keep one")
    return found[0] if found else None


def _read_raw(path: Path) -> tuple[pd.DataFrame, _Source]:
    source = _Source(path.name, path.suffix == ".csv")
    try:
        if source.csv:
            frame = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
        else:
            frame = pd.read_parquet(path)
    except Exception as error:  # a file that is not a table at all
        raise MeasurementError(f"{path.name}: cannot be read as a {path.suffix[1:]} table: {error}") from None
    frame.columns = [str(c).strip() for c in frame.columns]
    return frame, source


def _check_columns(frame: pd.DataFrame, spec: TableSpec, source: _Source) -> None:
    present = list(frame.columns)
    repeated = sorted({c for c in present if present.count(c) > 1})
    if repeated:
        raise MeasurementError(f"{source.file}: column {repeated[0]} appears more than once")
    expected = list(spec.columns)
    for column in present:
        if column in spec.columns:
            continue
        # the right quantity in another unit: name both, the documented unit first
        unit = column_unit(column)
        stem = column[: -len(unit) - 1] if unit else None
        for wanted in expected:
            wanted_unit = column_unit(wanted)
            if unit and wanted_unit and wanted[: -len(wanted_unit) - 1] == stem:
                raise MeasurementError(
                    f"{source.file}, column {column}: unit {unit} ({UNITS[unit]}) where the schema has "
                    f"{wanted} ({UNITS[wanted_unit]}); convert the values and name the column {wanted}")
        raise MeasurementError(f"{source.file}, column {column}: not a column of the {spec.name} table; "
                               f"expected exactly {expected}")
    missing = [c for c in expected if c not in present and c not in spec.optional_columns]
    if missing:
        raise MeasurementError(f"{source.file}, column {missing[0]}: missing; the {spec.name} table has the "
                               f"columns {expected}")


def _typed_column(values: pd.Series, column: str, kind: str, source: _Source) -> pd.Series:
    """The column converted to its kind, or a MeasurementError at the first bad value."""
    if kind in ("id", "id?", "quantity"):
        text = values.map(lambda v: "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v).strip())
        for row, value in enumerate(text):
            if kind == "id" and not value:
                raise MeasurementError(f"{source.at(row, column)}: an id is required, got an empty cell")
            if kind == "quantity" and value not in ("profile", "pitch"):
                raise MeasurementError(f"{source.at(row, column)}: expected 'profile' or 'pitch', got {value!r}")
        return text
    numbers = pd.to_numeric(values.map(lambda v: v.strip() if isinstance(v, str) else v), errors="coerce")
    numbers = numbers.astype(float)
    array = numbers.to_numpy()
    checks = [(~np.isfinite(array), "expected a finite number")]
    if kind == "int":
        checks.append((np.isfinite(array) & (array != np.round(array)), "expected an integer"))
    if kind == "nonneg":
        what = "a clearance" if "clearance" in column else "a magnitude (the phase carries the direction)"
        checks.append((array < 0, f"{what} must be >= 0"))
    for bad, message in checks:  # vectorised; the first offending row is reported
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise MeasurementError(f"{source.at(row, column)}: {message}, got {values.iloc[row]!r}")
    return numbers.astype(np.int64) if kind == "int" else numbers


def _read_table(path: Path, spec: TableSpec) -> tuple[pd.DataFrame, _Source]:
    frame, source = _read_raw(path)
    _check_columns(frame, spec, source)
    if frame.empty:
        raise MeasurementError(f"{source.file}: no rows")
    typed = pd.DataFrame({column: _typed_column(frame[column], column, spec.columns[column], source)
                          for column in spec.columns if column in frame.columns})
    for column in spec.optional_columns:
        if column not in typed.columns:
            typed[column] = ""
    typed = typed[list(spec.columns)]
    ids = typed[spec.id_column]
    if spec.one_row_per_part:
        seen: dict[str, int] = {}
        for row, value in enumerate(ids):
            if value in seen:
                raise MeasurementError(f"{source.at(row, spec.id_column)}: id {value!r} appears again "
                                       f"(first in row {seen[value] + 1})")
            seen[value] = row
    if spec.index_column is not None:
        _check_part_rows(typed, spec, source)
    return typed, source


def _check_part_rows(typed: pd.DataFrame, spec: TableSpec, source: _Source) -> None:
    """Every part has rows 1..index_count of its index column (pins 1..40, teeth 1..39), once each."""
    count, column = spec.index_count, spec.index_column
    for part, rows in typed.groupby(spec.id_column, sort=False).groups.items():
        rows = list(rows)
        values = typed.loc[rows, column].tolist()
        for row, value in zip(rows, values):
            if not 1 <= value <= count:
                raise MeasurementError(f"{source.at(row, column)}: {column} {value} of {part!r} is out of "
                                       f"1..{count}")
        repeated = sorted({v for v in values if values.count(v) > 1})
        if repeated:
            row = rows[values.index(repeated[0], values.index(repeated[0]) + 1)]
            raise MeasurementError(f"{source.at(row, column)}: {column} {repeated[0]} of {part!r} appears again")
        if len(values) != count:
            absent = sorted(set(range(1, count + 1)) - set(values))
            raise MeasurementError(
                f"{source.at(rows[0], column)}: {spec.id_column} {part!r} has {len(values)} {column}s "
                f"(rows {rows[0] + 1}..{rows[-1] + 1}); expected exactly {count}, {column}s 1..{count} once "
                f"each (missing {absent[:5]}{' ...' if len(absent) > 5 else ''})")


def read_measurements(directory) -> Measurements:
    """Read and validate every table of ``directory`` (see the module docstring).

    Checks, each failing with a :class:`MeasurementError` that names file, row and
    column: the tables' columns (missing, extra, or in another unit than the
    documented one), every value (finite numbers, integers, clearances and
    magnitudes >= 0, non-empty ids), each housing's 40 pins and each disc's 39 teeth,
    a disc profile given once (teeth or harmonics), and every id of the assembly
    table: it names a measured part of the right kind and position, and no part
    is used twice.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise MeasurementError(f"--measured: no such directory {str(directory)!r}")
    tables, sources = {}, {}
    for name, spec in TABLES.items():
        path = _find_file(directory, name)
        if path is None:
            if name in REQUIRED_TABLES:
                raise MeasurementError(f"{directory}: no {name}.csv (or {name}.parquet); a measured data set "
                                       f"has the tables {list(REQUIRED_TABLES)} (docs/measured.md)")
            continue
        tables[name], sources[name] = _read_table(path, spec)
    if "disc_teeth" not in tables and "disc_harmonics" not in tables:
        raise MeasurementError(f"{directory}: no disc_teeth.csv or disc_harmonics.csv: the discs' profiles "
                               f"are not measured")
    measurements = Measurements(directory, tables, sources)
    _check_discs(measurements)
    check_assembly(measurements)
    return measurements


def _check_discs(m: Measurements) -> None:
    discs, source = m.tables["discs"], m.sources["discs"]
    for row, position in enumerate(discs["position"]):
        if position not in (1, 2):
            raise MeasurementError(f"{source.at(row, 'position')}: expected 1 or 2 (the disc position the "
                                   f"disc is made for), got {position}")
    known = set(discs["disc_id"])
    with_profile: dict[str, str] = {}
    for name in ("disc_teeth", "disc_harmonics"):
        if name not in m.tables:
            continue
        table, where = m.tables[name], m.sources[name]
        for row, disc in enumerate(table["disc_id"]):
            if disc not in known:
                raise MeasurementError(f"{where.at(row, 'disc_id')}: disc {disc!r} is not in "
                                       f"{m.sources['discs'].file}")
            if with_profile.setdefault(disc, name) != name:
                raise MeasurementError(f"{where.at(row, 'disc_id')}: disc {disc!r} has a profile in both "
                                       f"disc_teeth and disc_harmonics; give one")
        if name == "disc_harmonics":
            for row, order in enumerate(table["order"]):
                if not 0 <= order < N_PROFILE_ORDERS:
                    raise MeasurementError(f"{where.at(row, 'order')}: expected an order 0..{N_PROFILE_ORDERS - 1},"
                                           f" got {order}")
            keys = list(zip(table["disc_id"], table["quantity"], table["order"]))
            for row, key in enumerate(keys):
                if keys.index(key) != row:
                    raise MeasurementError(f"{where.at(row, 'order')}: order {key[2]} of the {key[1]} of disc "
                                           f"{key[0]!r} appears again (row {keys.index(key) + 1})")
    for row, disc in enumerate(discs["disc_id"]):
        if disc not in with_profile:
            raise MeasurementError(f"{source.at(row, 'disc_id')}: disc {disc!r} has no profile measurement "
                                   f"(no rows in disc_teeth or disc_harmonics)")


def check_assembly(m: Measurements) -> None:
    """The assembly table of ``m`` against its part tables (see :func:`read_measurements`)."""
    assembly, source = m.tables["assembly"], m.sources["assembly"]
    positions = dict(zip(m.tables["discs"]["disc_id"], m.tables["discs"]["position"]))
    used: dict[tuple[str, str], tuple[int, str]] = {}
    known = {table: set(m.ids(table)) for table in set(ASSEMBLY_PARTS.values())}
    for row, record in enumerate(assembly.to_dict("records")):
        for column, table in ASSEMBLY_PARTS.items():
            part = record[column]
            if column == "pin_group_id" and not part:
                continue
            if part not in known[table]:
                found = f"{m.sources[table].file}" if table in m.sources else f"{table}.csv (absent)"
                raise MeasurementError(f"{source.at(row, column)}: {part!r} has no measurement in {found}")
            if column.startswith("disc") and positions[part] != int(column[4]):
                raise MeasurementError(f"{source.at(row, column)}: disc {part!r} is made for position "
                                       f"{positions[part]}, not {column[4]}")
            if table == "pin_groups":
                continue  # a group is a stock of pin sets, counted below
            if (table, part) in used:
                first_row, first_column = used[(table, part)]
                raise MeasurementError(f"{source.at(row, column)}: {part!r} is already used in row "
                                       f"{first_row + 1}, column {first_column}")
            used[(table, part)] = (row, column)
    if "pin_groups" in m.tables:
        stock = dict(zip(m.tables["pin_groups"]["pin_group_id"], m.tables["pin_groups"]["sets"]))
        taken = assembly["pin_group_id"][assembly["pin_group_id"] != ""].value_counts()
        for group, count in taken.items():
            if count > stock[group]:
                row = int(np.flatnonzero(assembly["pin_group_id"].to_numpy() == group)[stock[group]])
                raise MeasurementError(f"{source.at(row, 'pin_group_id')}: pin group {group!r} has "
                                       f"{stock[group]} sets in {m.sources['pin_groups'].file}; "
                                       f"{count} units use it")


# -- the mapping onto the error set ----------------------------------------------------

def _part(m: Measurements, name: str, part_id: str) -> pd.DataFrame:
    return m.rows(name, part_id)


def _polar_from_xy(x_um, y_um, reference_rad) -> tuple[np.ndarray, np.ndarray]:
    """Magnitude (um) and phase (deg) of a centre deviation (x, y) in a part frame, the phase
    measured from the nominal direction ``reference_rad`` of that centre."""
    x, y = np.asarray(x_um, dtype=float), np.asarray(y_um, dtype=float)
    phase = np.degrees(np.arctan2(y, x) - np.asarray(reference_rad))
    return np.hypot(x, y), np.mod(phase, 360.0)


def assembled_errors(m: Measurements, housing=None, pin_group=None, discs=(None, None),
                     crank_shafts=(None, None, None), carrier=None, bearing_set=None) -> dict:
    """The error set of parts put together, in the mapping form of :meth:`ErrorSet.from_dict`.

    Each argument is a part id (``discs[j]`` in disc position j + 1, ``crank_shafts[i]``
    at crank position i + 1) or None for an ideal part.  A pin group, if given, sets
    every pin's radius deviation (the housing's own pin radii are then not used).
    The mapping (docs/measured.md):

    * pins: radial, pitch and radius deviations as measured (housing frame = the
      model's fixed frame, x through pin 1's nominal centre);
    * disc crank bore i, centre deviation (x, y) in the disc frame (x through bore 1's
      nominal centre): ``disc_bore`` magnitude hypot(x, y), phase atan2(y, x) - phi_i;
    * disc profile: ``tooth_um`` (tooth space m at psi_j + 2 pi (m - 1) / 39) or the
      harmonics A sin(n theta + p) of the body angle theta, as ``from_dict`` reads them;
    * crank shaft at position i, cam j: ``cam_eccentricity[j, i]`` = (cam{j}_error_um,
      cam{j}_phase_deg), the phase from that cam's nominal eccentric direction;
    * carrier hole i: ``carrier_hole`` as the bores; offset (x, y) in the housing frame:
      ``carrier_assembly`` magnitude hypot, phase atan2(y, x);
    * bearings: the clearances as measured.
    """
    crank_angles = np.asarray(CRANK_ANGLES)
    out: dict = {}
    if housing is not None:
        rows = _part(m, "housings", housing).sort_values("pin")
        out["pin_radial"] = {"deviation_um": rows["radial_deviation_um"].tolist()}
        out["pin_pitch"] = {"deviation_um": rows["pitch_deviation_um"].tolist()}
        out["pin_radius"] = {"deviation_um": rows["pin_radius_deviation_um"].tolist()}
    if pin_group is not None:
        group = _part(m, "pin_groups", pin_group).iloc[0]
        out["pin_radius"] = {"deviation_um": float(group["pin_radius_deviation_um"])}
    if any(d is not None for d in discs):
        magnitude, phase = np.zeros((N_DISCS, N_CRANKS)), np.zeros((N_DISCS, N_CRANKS))
        teeth = {"disc_profile_radial": np.zeros((N_DISCS, N_TEETH)), "disc_pitch": np.zeros((N_DISCS, N_TEETH))}
        harmonics = {"disc_profile_radial": [], "disc_pitch": []}
        for j, disc in enumerate(discs):
            if disc is None:
                continue
            row = _part(m, "discs", disc).iloc[0]
            x = [row[f"bore{i}_x_um"] for i in range(1, N_CRANKS + 1)]
            y = [row[f"bore{i}_y_um"] for i in range(1, N_CRANKS + 1)]
            magnitude[j], phase[j] = _polar_from_xy(x, y, crank_angles)
            if "disc_teeth" in m.tables and not _part(m, "disc_teeth", disc).empty:
                rows = _part(m, "disc_teeth", disc).sort_values("tooth")
                teeth["disc_profile_radial"][j] = rows["profile_deviation_um"].to_numpy()
                teeth["disc_pitch"][j] = rows["pitch_deviation_um"].to_numpy()
            else:
                for h in _part(m, "disc_harmonics", disc).to_dict("records"):
                    key = "disc_profile_radial" if h["quantity"] == "profile" else "disc_pitch"
                    harmonics[key].append({"order": int(h["order"]), "amplitude_um": float(h["amplitude_um"]),
                                           "phase_deg": float(h["phase_deg"]), "disc": j + 1})
        out["disc_bore"] = {"magnitude_um": magnitude.tolist(), "phase_deg": phase.tolist()}
        for key in teeth:
            out[key] = {"tooth_um": teeth[key].tolist(), "harmonics": harmonics[key]}
    if any(c is not None for c in crank_shafts):
        magnitude, phase = np.zeros((N_DISCS, N_CRANKS)), np.zeros((N_DISCS, N_CRANKS))
        for i, shaft in enumerate(crank_shafts):
            if shaft is None:
                continue
            row = _part(m, "crank_shafts", shaft).iloc[0]
            for j in range(N_DISCS):
                magnitude[j, i] = row[f"cam{j + 1}_error_um"]
                phase[j, i] = row[f"cam{j + 1}_phase_deg"]
        out["cam_eccentricity"] = {"magnitude_um": magnitude.tolist(), "phase_deg": phase.tolist()}
    if carrier is not None:
        row = _part(m, "carriers", carrier).iloc[0]
        magnitude, phase = _polar_from_xy([row[f"hole{i}_x_um"] for i in range(1, N_CRANKS + 1)],
                                          [row[f"hole{i}_y_um"] for i in range(1, N_CRANKS + 1)], crank_angles)
        out["carrier_hole"] = {"magnitude_um": magnitude.tolist(), "phase_deg": phase.tolist()}
        magnitude, phase = _polar_from_xy(row["offset_x_um"], row["offset_y_um"], 0.0)
        out["carrier_assembly"] = {"magnitude_um": float(magnitude), "phase_deg": float(phase)}
    if bearing_set is not None:
        row = _part(m, "bearings", bearing_set).iloc[0]
        out["cam_bore_clearance"] = {"clearance_um": [[float(row[f"cam_bore_clearance_disc{j}_crank{i}_um"])
                                                       for i in range(1, N_CRANKS + 1)]
                                                      for j in range(1, N_DISCS + 1)]}
        out["crank_hole_clearance"] = {"clearance_um": [float(row[f"crank_hole_clearance_crank{i}_um"])
                                                        for i in range(1, N_CRANKS + 1)]}
        out["carrier_clearance"] = {"clearance_um": float(row["carrier_clearance_um"])}
    return out


def unit_errors(m: Measurements, unit_id: str) -> dict:
    """The error set of unit ``unit_id`` of the assembly table, as :func:`assembled_errors`."""
    row = m.unit_row(unit_id)
    return assembled_errors(m, housing=row["housing_id"], pin_group=row["pin_group_id"] or None,
                            discs=(row["disc1_id"], row["disc2_id"]),
                            crank_shafts=tuple(row[f"crank_shaft{i}_id"] for i in range(1, N_CRANKS + 1)),
                            carrier=row["carrier_id"], bearing_set=row["bearing_set_id"])


def unit_error_set(m: Measurements, unit_id: str) -> ErrorSet:
    """The :class:`ErrorSet` of one unit of the assembly table (SI, the model's conventions)."""
    return ErrorSet.from_dict(unit_errors(m, unit_id))


# -- writing (the inverse mapping, for synthetic data sets) -----------------------------

def _profile_at_teeth(cos: np.ndarray, sin: np.ndarray, offset: float) -> np.ndarray:
    """The Fourier series sum_n cos_n cos(n theta) + sin_n sin(n theta) at the tooth spaces
    theta_m = offset + 2 pi m / 39 (the inverse of errors.tooth_values_to_fourier)."""
    theta = offset + 2 * np.pi * np.arange(N_TEETH) / N_TEETH
    n = np.arange(cos.size)[:, None]
    return cos @ np.cos(n * theta) + sin @ np.sin(n * theta)


def unit_part_tables(errors: ErrorSet, unit_id: str, ids: dict | None = None) -> dict[str, pd.DataFrame]:
    """The part tables of one unit whose errors are ``errors``: the inverse of
    :func:`unit_error_set` (what a CMM would report of its parts), ids ``<unit>-H``,
    ``<unit>-D1``, ... unless ``ids`` (assembly column -> id) says otherwise.  Errors that
    no part table holds (sun, planets) must be zero."""
    for name in ("sun_eccentricity", "sun_assembly", "planet_eccentricity"):
        if np.any(np.asarray(getattr(errors, name)) != 0):
            raise ValueError(f"errors.{name}: no measurement table holds it (docs/measured.md); it must be 0")
    default = {"housing_id": "H", "disc1_id": "D1", "disc2_id": "D2", "crank_shaft1_id": "C1",
               "crank_shaft2_id": "C2", "crank_shaft3_id": "C3", "carrier_id": "K", "bearing_set_id": "B"}
    ids = {column: f"{unit_id}-{suffix}" for column, suffix in default.items()} | dict(ids or {})
    um, angles = 1e6, np.asarray(CRANK_ANGLES)
    tables = {"housings": pd.DataFrame({
        "housing_id": ids["housing_id"], "pin": np.arange(1, N_PINS + 1),
        "radial_deviation_um": errors.pin_radial * um, "pitch_deviation_um": errors.pin_pitch * um,
        "pin_radius_deviation_um": errors.pin_radius * um})}
    discs, teeth = [], []
    for j in range(N_DISCS):
        disc = ids[f"disc{j + 1}_id"]
        direction = angles + errors.disc_bore_phase[j]
        row = {"disc_id": disc, "position": j + 1}
        for i in range(N_CRANKS):
            row[f"bore{i + 1}_x_um"] = errors.disc_bore[j, i] * np.cos(direction[i]) * um
            row[f"bore{i + 1}_y_um"] = errors.disc_bore[j, i] * np.sin(direction[i]) * um
        discs.append(row)
        offset = DISC_TOOTH_SPACE_OFFSET[j]
        teeth.append(pd.DataFrame({
            "disc_id": disc, "tooth": np.arange(1, N_TEETH + 1),
            "profile_deviation_um": _profile_at_teeth(errors.disc_profile_radial_cos[j],
                                                      errors.disc_profile_radial_sin[j], offset) * um,
            "pitch_deviation_um": _profile_at_teeth(errors.disc_pitch_cos[j], errors.disc_pitch_sin[j],
                                                    offset) * um}))
    tables["discs"] = pd.DataFrame(discs)
    tables["disc_teeth"] = pd.concat(teeth, ignore_index=True)
    tables["crank_shafts"] = pd.DataFrame([
        {"crank_shaft_id": ids[f"crank_shaft{i + 1}_id"],
         **{key: value for j in range(N_DISCS) for key, value in
            ((f"cam{j + 1}_error_um", errors.cam_eccentricity[j, i] * um),
             (f"cam{j + 1}_phase_deg", np.degrees(errors.cam_eccentricity_phase[j, i]) % 360.0))}}
        for i in range(N_CRANKS)])
    carrier = {"carrier_id": ids["carrier_id"]}
    for i in range(N_CRANKS):
        direction = angles[i] + errors.carrier_hole_phase[i]
        carrier[f"hole{i + 1}_x_um"] = errors.carrier_hole[i] * np.cos(direction) * um
        carrier[f"hole{i + 1}_y_um"] = errors.carrier_hole[i] * np.sin(direction) * um
    carrier["offset_x_um"] = errors.carrier_assembly * np.cos(errors.carrier_assembly_phase) * um
    carrier["offset_y_um"] = errors.carrier_assembly * np.sin(errors.carrier_assembly_phase) * um
    tables["carriers"] = pd.DataFrame([carrier])
    bearings = {"bearing_set_id": ids["bearing_set_id"]}
    for j in range(N_DISCS):
        for i in range(N_CRANKS):
            bearings[f"cam_bore_clearance_disc{j + 1}_crank{i + 1}_um"] = errors.cam_bore_clearance[j, i] * um
    for i in range(N_CRANKS):
        bearings[f"crank_hole_clearance_crank{i + 1}_um"] = errors.crank_hole_clearance[i] * um
    bearings["carrier_clearance_um"] = errors.carrier_clearance * um
    tables["bearings"] = pd.DataFrame([bearings])
    tables["assembly"] = pd.DataFrame([{"unit_id": unit_id, **{c: ids.get(c, "") for c in
                                                               TABLES["assembly"].columns if c != "unit_id"}}])
    return tables


def write_measurements(tables: dict[str, pd.DataFrame], directory, decimals: int = 4) -> dict[str, Path]:
    """Write part tables as CSV files (``<name>.csv``, columns in schema order, numbers
    rounded to ``decimals``, each file atomically); returns the paths.  Values of
    ``tables`` may be lists of frames, concatenated in order."""
    directory = Path(directory)
    paths = {}
    for name, frame in tables.items():
        if isinstance(frame, (list, tuple)):
            frame = pd.concat(frame, ignore_index=True)
        frame = frame[list(TABLES[name].columns)].copy()
        for column, kind in TABLES[name].columns.items():
            if kind in ("num", "nonneg"):
                # + 0.0 turns a rounded -0.0 into 0.0
                frame[column] = frame[column].astype(float).round(decimals) + 0.0
        text = frame.to_csv(index=False, lineterminator="\n", float_format=f"%.{decimals}f")
        paths[name] = atomic_write(directory / f"{name}.csv", lambda sink, text=text: sink.write(text), mode="w")
    return paths


# -- every unit of a data set ----------------------------------------------------------

def units_schema():
    """The schema of :func:`units_table`: the assembly's id columns, then the results'."""
    import pyarrow as pa
    from rvmodel.study.runner import FAILURE_MESSAGE, RESULT_METRICS, RUN_RECORD
    return pa.schema([pa.field(c, pa.string(), nullable=False) for c in TABLES["assembly"].columns]
                     + [pa.field(c, pa.float64(), nullable=False) for c in RESULT_METRICS]
                     + [pa.field(c, pa.int64(), nullable=False) for c in RUN_RECORD]
                     + [pa.field(FAILURE_MESSAGE, pa.string(), nullable=False)])


def units_table(m: Measurements, config, n_jobs: int = 1) -> pd.DataFrame:
    """One row per unit of the assembly table: its part ids and its TE metrics
    (:data:`rvmodel.study.runner.RESULT_METRICS` and the run record), run at
    ``config``'s operating point and solver (a :class:`~rvmodel.simulation.SimulationConfig`;
    its errors are not used) with ``n_jobs`` workers."""
    from rvmodel.study.runner import evaluate_error_sets
    from rvmodel.simulation import SOLVERS
    error_sets = [unit_error_set(m, unit) for unit in m.units]
    default_steps = SOLVERS[config.solver].__kwdefaults__["steps_per_crank_rev"]
    kwargs = {"parameters": config.parameters, "operating": config.operating, "solver": config.solver,
              "steps_per_crank_rev": default_steps, **config.solver_options}
    results = evaluate_error_sets(error_sets, None, n_jobs=n_jobs, simulation_kwargs=kwargs)
    table = m.tables["assembly"].reset_index(drop=True).copy()
    return pd.concat([table, results.drop(columns="sample_id")], axis=1)
