"""Selective assembly of measured parts: which discs, crank shafts and pin sets go together.

Input: a measured data set (:mod:`rvmodel.io.measured`).  Each unit of its
assembly table keeps its housing, carrier and bearing set (the unit's
*frame*); the lots are every measured disc (per disc position), every crank
shaft, and the pin sets of the pin-diameter groups (if ``pin_groups`` is
there).  Output: the assignment of parts to units that gives the most units
within the spec limit (``objective='yield'``) or the least worst TE
(``'worst'``), as a new assembly table, compared with random assembly of
the same lots.

The cost model (approximate, and checked).  A unit's TE(t) is modelled as
its frame's TE plus, for each part, the change of TE that the part alone
brings to the ideal reducer:

    TE_u(t) ~ TE(frame_u) + sum over parts p of [TE(p alone) - TE(ideal)]

(superposition of each part's first-order effect; exact when the response is
linear in the errors, which it is while every contact that carries load stays
in contact).  It costs one model run per frame, per disc, per crank shaft
and crank position (3), per pin group, and one ideal run: 1 + K + D + 3C + G
runs, whatever the number of assemblies then looked at; any assembly's TE
curves are then sums of stored curves.  The assembly found is run through
the full model, and so are the as-built assembly and ``n_validate`` random
ones, so that every result table says how far the additive model is from the
model (``surrogate_arcsec`` against ``model_arcsec``).

The search (:func:`rvmodel.methods.assignment.block_assignment`): exact
assignments (``scipy.optimize.linear_sum_assignment``) of one slot kind at a
time, the others held, repeated until nothing improves, from the as-built
assembly and from random starts.  Each step is optimal for the cost model;
the whole is a local search, equal to the brute-force optimum on tiny lots
(tests/test_selective.py).

Example
-------
>>> from pathlib import Path
>>> from rvmodel.io.measured import read_measurements
>>> from rvmodel.simulation import SimulationConfig
>>> m = read_measurements(Path(__file__).resolve().parents[2] / "examples" / "measured")
>>> config = SimulationConfig.from_dict({"solver": {"steps_per_crank_rev": 8}})
>>> result = selective_assembly(m, config, spec_limit_arcsec=20.0, n_random=20)
>>> len(result.assembly), int(result.comparison["units_in_spec"].iloc[0]) >= 0
(8, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa

from rvmodel.reducer.errors import ErrorSet
from rvmodel.io.measured import TABLES, Measurements, assembled_errors
from rvmodel.metrics import ARCSEC_PER_RAD
from rvmodel.methods.assignment import block_assignment, milp_assignment, random_assignment, unit_metrics

__all__ = ["METRICS", "Lots", "measured_lots", "part_responses", "selective_assembly", "SelectiveResult",
           "COMPARISON_COLUMNS", "UNIT_COLUMNS", "UNITS_SCHEMA", "COMPARISON_SCHEMA", "write_selective"]

#: Metrics of a TE curve (arcsec) the assembly may be judged by.
METRICS = {"te_p2p": lambda te: te.max(axis=-1) - te.min(axis=-1),
           "te_max_abs": lambda te: np.abs(te).max(axis=-1)}

#: Up to this many (unit, slot, part) choices the MILP proves its optimum within seconds
#: (2 units of 2 + 2 discs and 6 crank shafts: 44); the example's 8 units (1,024) it
#: does not within minutes.
EXACT_MAX_CHOICES = 100

ASSEMBLY_COLUMNS = list(TABLES["assembly"].columns)
UNIT_COLUMNS = ASSEMBLY_COLUMNS + ["metric", "surrogate_arcsec", "model_arcsec", "in_spec"]
COMPARISON_COLUMNS = ["assembly", "index", "evaluated_by", "metric", "n_units", "units_in_spec",
                      "worst_arcsec", "mean_arcsec"]
UNITS_SCHEMA = pa.schema([pa.field(c, pa.string(), nullable=False) for c in ASSEMBLY_COLUMNS + ["metric"]]
                         + [pa.field(c, pa.float64(), nullable=False) for c in ("surrogate_arcsec", "model_arcsec")]
                         + [pa.field("in_spec", pa.bool_(), nullable=False)])
COMPARISON_SCHEMA = pa.schema(
    [pa.field(c, pa.string(), nullable=False) for c in ("assembly",)]
    + [pa.field("index", pa.int64(), nullable=False)]
    + [pa.field(c, pa.string(), nullable=False) for c in ("evaluated_by", "metric")]
    + [pa.field(c, pa.int64(), nullable=False) for c in ("n_units", "units_in_spec")]
    + [pa.field(c, pa.float64(), nullable=False) for c in ("worst_arcsec", "mean_arcsec")])


@dataclass
class Lots:
    """The frames (assembly rows: unit, housing, carrier, bearing set) and the parts to
    choose from: ``slots`` is a list of (assembly column, lot name, part ids), one
    entry per slot kind; the crank positions share the lot 'crank_shafts', and a pin
    group appears once per set in stock."""

    frames: pd.DataFrame
    slots: list

    @property
    def n_units(self) -> int:
        return len(self.frames)


def measured_lots(m: Measurements) -> Lots:
    """The frames of ``m``'s assembly table and every measured disc, crank shaft and pin set."""
    frames = m.tables["assembly"][["unit_id", "housing_id", "carrier_id", "bearing_set_id"]].reset_index(drop=True)
    discs = m.tables["discs"]
    slots = [(f"disc{j}_id", f"discs_position_{j}", list(discs["disc_id"][discs["position"] == j]))
             for j in (1, 2)]
    shafts = m.ids("crank_shafts")
    slots += [(f"crank_shaft{i}_id", "crank_shafts", shafts) for i in (1, 2, 3)]
    if "pin_groups" in m.tables:
        groups = m.tables["pin_groups"]
        sets = [g for g, n in zip(groups["pin_group_id"], groups["sets"]) for _ in range(int(n))]
        slots.append(("pin_group_id", "pin_sets", sets))
    lots = Lots(frames, slots)
    for column, lot, parts in slots:
        need = lots.n_units * sum(1 for _, name, _ in slots if name == lot)
        if len(parts) < need:
            raise ValueError(f"{lot}: {len(parts)} measured for {need} places in {lots.n_units} units "
                             f"(assembly column {column})")
    return lots


def _run_te(error_sets: list[ErrorSet], config) -> np.ndarray:
    """TE(t) in arcsec of each error set, at ``config``'s operating point and solver."""
    from rvmodel.simulation import simulate
    return np.array([simulate(errors, config.parameters, config.operating, config.solver,
                              **config.solver_options).te * ARCSEC_PER_RAD for errors in error_sets])


def _frame_errors(m: Measurements, frame: dict, own_pins: bool) -> dict:
    errors = assembled_errors(m, housing=frame["housing_id"], carrier=frame["carrier_id"],
                              bearing_set=frame["bearing_set_id"])
    if not own_pins:
        errors["pin_radius"] = {"deviation_um": 0.0}  # the unit's pins come from a pin group
    return errors


def _slot_errors(m: Measurements, column: str, part: str) -> dict:
    if column.startswith("disc"):
        discs = [None, None]
        discs[int(column[4]) - 1] = part
        return assembled_errors(m, discs=tuple(discs))
    if column.startswith("crank_shaft"):
        shafts = [None, None, None]
        shafts[int(column[11]) - 1] = part
        return assembled_errors(m, crank_shafts=tuple(shafts))
    return assembled_errors(m, pin_group=part)


def part_responses(m: Measurements, lots: Lots, config) -> tuple[np.ndarray, list, int]:
    """The additive model's data: each frame's TE(t) (units, T), and per slot kind the TE
    change of each of its parts (parts, T), arcsec; and the number of model runs made."""
    own_pins = not any(column == "pin_group_id" for column, _, _ in lots.slots)
    jobs = [ErrorSet()] + [ErrorSet.from_dict(_frame_errors(m, frame, own_pins))
                           for frame in lots.frames.to_dict("records")]
    index: dict = {}
    for column, _, parts in lots.slots:
        for part in parts:
            if (column, part) not in index:
                index[(column, part)] = len(jobs)
                jobs.append(ErrorSet.from_dict(_slot_errors(m, column, part)))
    te = _run_te(jobs, config)
    ideal, base = te[0], te[1:1 + lots.n_units]
    slot_kinds = [(lot, np.array([te[index[(column, part)]] - ideal for part in parts]))
                  for column, lot, parts in lots.slots]
    return base, slot_kinds, len(jobs)


@dataclass
class SelectiveResult:
    """The chosen assembly (an assembly table), its units with surrogate and model metrics,
    the comparison of assemblies (selective, as built, random), and the run count."""

    assembly: pd.DataFrame
    units: pd.DataFrame
    comparison: pd.DataFrame
    model_runs: int
    surrogate_error_arcsec: float
    method: str = "search"


def _as_built_start(lots: Lots, built: pd.DataFrame) -> list | None:
    """The as-built assembly as lot indices (a start for the search), or None if it uses
    parts outside the lots (a unit whose pins are its housing's own)."""
    start, taken = [], {}
    for column, lot, ids in lots.slots:
        chosen = []
        for part in built[column]:
            free = [k for k, p in enumerate(ids) if p == part and k not in taken.setdefault(lot, set())]
            if not free:
                return None
            taken[lot].add(free[0])
            chosen.append(free[0])
        start.append(np.array(chosen))
    return start


def _assembly_table(lots: Lots, parts: list) -> pd.DataFrame:
    table = lots.frames.copy()
    table["pin_group_id"] = ""
    for (column, _, ids), chosen in zip(lots.slots, parts):
        table[column] = [ids[p] for p in chosen]
    return table[ASSEMBLY_COLUMNS]


def _model_metrics(m: Measurements, table: pd.DataFrame, config, metric) -> np.ndarray:
    from rvmodel.io.measured import unit_errors
    view = Measurements(m.directory, {**m.tables, "assembly": table}, m.sources)
    sets = [ErrorSet.from_dict(unit_errors(view, unit)) for unit in table["unit_id"]]
    return METRICS[metric](_run_te(sets, config))


def _summary(name, index, by, metric, values, limit) -> dict:
    values = np.asarray(values, dtype=float)
    return {"assembly": name, "index": index, "evaluated_by": by, "metric": metric, "n_units": values.size,
            "units_in_spec": int(np.sum(values <= limit)), "worst_arcsec": float(values.max()),
            "mean_arcsec": float(values.mean())}


def selective_assembly(m: Measurements, config, spec_limit_arcsec: float, metric: str = "te_p2p",
                       objective: str = "yield", n_random: int = 200, n_validate: int = 2, seed: int = 0,
                       method: str = "auto") -> SelectiveResult:
    """Choose the parts of every unit of ``m``'s assembly table from the measured lots.

    Parameters
    ----------
    m : the measured data set; its assembly table gives the units' frames and the
        as-built assembly.
    config : :class:`rvmodel.simulation.SimulationConfig`, how to run the model (its
        errors are not used).
    spec_limit_arcsec, metric : a unit is within spec when its ``metric`` ('te_p2p' or
        'te_max_abs', arcsec) is at most the limit.
    objective : 'yield' (most units within spec, then least sum) or 'worst'.
    n_random : random assemblies of the same lots to compare with (additive model);
        the first ``n_validate`` of them also run through the full model.
    seed : seeds the random starts and the random assemblies.
    method : 'exact' (:func:`~rvmodel.methods.assignment.milp_assignment`, the proven
        optimum of the additive model; small lots only), 'search'
        (:func:`~rvmodel.methods.assignment.block_assignment`) or 'auto': exact up to
        :data:`EXACT_MAX_CHOICES` part-slot choices, else search.
    """
    if metric not in METRICS:
        raise ValueError(f"metric: expected one of {sorted(METRICS)}, got {metric!r}")
    if not (isinstance(spec_limit_arcsec, (int, float)) and spec_limit_arcsec > 0):
        raise ValueError(f"spec_limit_arcsec: expected a number > 0, got {spec_limit_arcsec!r}")
    if n_random < n_validate or n_validate < 0:
        raise ValueError(f"n_validate: expected 0 <= n_validate <= n_random ({n_random}), got {n_validate}")
    lots = measured_lots(m)
    base, slot_kinds, runs = part_responses(m, lots, config)
    score = METRICS[metric]
    built = m.tables["assembly"]
    start = _as_built_start(lots, built)
    choices = lots.n_units * sum(len(parts) for _, _, parts in lots.slots)
    if method not in ("auto", "exact", "search"):
        raise ValueError(f"method: expected 'auto', 'exact' or 'search', got {method!r}")
    if method == "auto":
        method = "exact" if choices <= EXACT_MAX_CHOICES else "search"
    if method == "exact":
        best = milp_assignment(base, slot_kinds, metric[3:], objective, spec_limit_arcsec)
    else:
        best = block_assignment(base, slot_kinds, score, objective, spec_limit_arcsec, start=start, seed=seed)
    selective = _assembly_table(lots, best.parts)
    model = _model_metrics(m, selective, config, metric)
    rows = [_summary("selective", 0, "surrogate", metric, best.metrics, spec_limit_arcsec),
            _summary("selective", 0, "model", metric, model, spec_limit_arcsec)]
    as_built = _model_metrics(m, built, config, metric)
    rows.append(_summary("as_built", 0, "model", metric, as_built, spec_limit_arcsec))
    runs += 2 * lots.n_units
    rng = np.random.default_rng([seed, 1])
    errors = [np.abs(best.metrics - model)]
    for k in range(n_random):
        parts = random_assignment(lots.n_units, slot_kinds, rng)
        surrogate = unit_metrics(base, slot_kinds, parts, score)
        rows.append(_summary("random", k, "surrogate", metric, surrogate, spec_limit_arcsec))
        if k < n_validate:
            full = _model_metrics(m, _assembly_table(lots, parts), config, metric)
            runs += lots.n_units
            rows.append(_summary("random", k, "model", metric, full, spec_limit_arcsec))
            errors.append(np.abs(surrogate - full))
    units = selective.copy()
    units["metric"] = metric
    units["surrogate_arcsec"] = best.metrics
    units["model_arcsec"] = model
    units["in_spec"] = model <= spec_limit_arcsec
    comparison = pd.DataFrame(rows, columns=COMPARISON_COLUMNS)
    return SelectiveResult(selective, units, comparison, runs, float(np.concatenate(errors).max()), method)


def write_selective(result: SelectiveResult, out_dir, metadata: dict, spec_limit_arcsec: float) -> dict[str, Path]:
    """``assembly.csv`` (the chosen assembly, an assembly table of the same data set),
    ``selective_units.parquet``, ``assembly_comparison.parquet`` and
    ``assembly_comparison.png``; returns the paths."""
    from rvmodel.io.measured import write_measurements
    from rvmodel.io.tables import write_table
    from rvmodel.io.plots import plot_assembly_comparison
    out_dir = Path(out_dir)
    meta = {**metadata, "rvmodel.model_runs": result.model_runs, "rvmodel.method": result.method,
            "rvmodel.surrogate_error_arcsec": result.surrogate_error_arcsec}
    return {
        "assembly": write_measurements({"assembly": result.assembly}, out_dir)["assembly"],
        "units": write_table(result.units, out_dir / "selective_units.parquet", UNITS_SCHEMA, meta),
        "comparison": write_table(result.comparison, out_dir / "assembly_comparison.parquet", COMPARISON_SCHEMA,
                                  meta),
        "plot": plot_assembly_comparison(result.comparison, spec_limit_arcsec, out_dir / "assembly_comparison.png"),
    }
