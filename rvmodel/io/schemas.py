"""Explicit pyarrow schemas of the analysis tables, and their provenance metadata.

Every table is written with :func:`write_analysis_table`, i.e. through
:func:`rvmodel.io.tables.write_table` with its schema here and the metadata of
:func:`table_metadata` (scenario hash, seed, n_base, the scenario itself,
package versions; no timestamps, so reruns are byte-identical).

The design's columns depend on the scenario's inputs, so its schema is built
per scenario by :func:`DESIGN_SCHEMA`.

Example
-------
>>> from rvmodel.io.tables import check_unit_suffixes
>>> from rvmodel.io import schemas
>>> check_unit_suffixes(SOBOL_SCHEMA, unitless=schemas.UNITLESS["sobol"])["st_conf"] is None
True
"""

from __future__ import annotations

import pyarrow as pa

from rvmodel.io.tables import write_table
from rvmodel.study.design import design_inputs
from rvmodel.study.globalsa import CONVERGENCE_COLUMNS, INDEX_COLUMNS, LINEAR_VS_SOBOL_COLUMNS
from rvmodel.study.local import local_columns
from rvmodel.study.montecarlo import ACCEPTANCE_SUMMARY_COLUMNS, LIMIT_YIELD_COLUMNS, MONTE_CARLO_COLUMNS
from rvmodel.study.readings import CLOSEST_COLUMNS, READINGS_COLUMNS
from rvmodel.study.runner import FAILURE_MESSAGE, RUN_RECORD, result_metrics

__all__ = ["DESIGN_SCHEMA", "RESULTS_SCHEMA", "LOCAL_SCHEMA", "SOBOL_SCHEMA", "CONVERGENCE_SCHEMA",
           "LINEAR_VS_SOBOL_SCHEMA", "MONTE_CARLO_SCHEMA", "ACCEPTANCE_SUMMARY_SCHEMA", "LIMIT_YIELD_SCHEMA",
           "READINGS_SCHEMA",
           "CLOSEST_READINGS_SCHEMA", "SURROGATE_SCHEMA", "SURROGATE_SOBOL_SCHEMA", "RARE_EVENT_SCHEMA",
           "ALLOCATION_SCHEMA", "ALLOCATION_PATH_SCHEMA", "UNITLESS", "table_metadata", "write_analysis_table"]

_F, _I, _S, _B = pa.float64(), pa.int64(), pa.string(), pa.bool_()


def _schema(columns, types: dict) -> pa.Schema:
    schema = pa.schema([pa.field(name, types[name], nullable=False) for name in columns])
    assert schema.names == list(columns)
    return schema


def DESIGN_SCHEMA(scenario) -> pa.Schema:  # noqa: N802 (a schema "constant" built per scenario)
    """``sample_id`` then one float64 per input of the scenario."""
    return pa.schema([pa.field("sample_id", _I, nullable=False)]
                     + [pa.field(name, _F, nullable=False) for name, _ in design_inputs(scenario)])


def RESULTS_SCHEMA(scenario) -> pa.Schema:  # noqa: N802 (a schema "constant" built per scenario)
    """``sample_id``, the scenario's metric columns (:func:`~rvmodel.study.runner.result_metrics`:
    the acceptance figures too where it has an ``acceptance`` section), the run record and
    the failure's message."""
    metrics = result_metrics(scenario)
    return _schema(["sample_id", *metrics, *RUN_RECORD, FAILURE_MESSAGE],
                   {"sample_id": _I} | {m: _F for m in metrics} | {r: _I for r in RUN_RECORD} | {FAILURE_MESSAGE: _S})


def LOCAL_SCHEMA(scenario) -> pa.Schema:  # noqa: N802
    """The columns of :func:`~rvmodel.study.local.local_columns`: floats, the ``reliable_*`` flags
    boolean, the failed runs' count and first message."""
    columns = local_columns(scenario)
    return _schema(columns, {c: _B if c.startswith("reliable_") else _F for c in columns}
                   | {"error_type": _S, "label": _S, "n_failed_runs": _I, "failure_message": _S})

SOBOL_SCHEMA = _schema(INDEX_COLUMNS, {"error_type": _S, "label": _S, "metric": _S}
                       | {c: _F for c in ("s1", "s1_conf", "st", "st_conf")})

CONVERGENCE_SCHEMA = _schema(CONVERGENCE_COLUMNS, {"n_base": _I, "error_type": _S, "label": _S, "metric": _S}
                             | {c: _F for c in ("s1", "s1_conf", "st", "st_conf")})

LINEAR_VS_SOBOL_SCHEMA = _schema(LINEAR_VS_SOBOL_COLUMNS,
                                 {"error_type": _S, "label": _S, "metric": _S, "mode": _S, "disagree": _B}
                                 | {c: _F for c in ("s_arcsec_per_um", "std_um", "linear_pct", "st",
                                                    "sobol_share_pct")})

MONTE_CARLO_SCHEMA = _schema(MONTE_CARLO_COLUMNS, {c: _F for c in MONTE_CARLO_COLUMNS}
                             | {"metric": _S, "spec_metric": _B, "n_samples": _I, "n_failed_runs": _I})

LIMIT_YIELD_SCHEMA = _schema(LIMIT_YIELD_COLUMNS, {c: _F for c in LIMIT_YIELD_COLUMNS}
                             | {"metric": _S, "n_samples": _I, "n_failed_runs": _I, "n_out_of_spec": _I})

ACCEPTANCE_SUMMARY_SCHEMA = _schema(ACCEPTANCE_SUMMARY_COLUMNS, {c: _F for c in ACCEPTANCE_SUMMARY_COLUMNS}
                                    | {"metric": _S, "n_samples": _I, "n_failed_runs": _I})

# the source study under each of its open readings (rvmodel.study.readings); the source
# states a sensitivity for some error types only: null elsewhere
READINGS_SCHEMA = pa.schema(
    [pa.field(c, {"error_type": _S, "cam_phases": _S, "clearance_shape": _S, "palmgren_reading": _S,
                  "default_reading": _B, "reliable_te_max_abs": _B, "reliable_te_p2p": _B}.get(c, _F),
              nullable=c != "source_stated_per_um") for c in READINGS_COLUMNS])

CLOSEST_READINGS_SCHEMA = _schema(CLOSEST_COLUMNS, {c: _S for c in CLOSEST_COLUMNS[:6] if c != "source_stated_per_um"}
                                  | {c: _F for c in ("source_stated_per_um", "value_per_um", "relative_difference",
                                                     "default_reading_value_per_um")})

def table_metadata(scenario, kind: str | None = None) -> dict:
    """Provenance of a table: scenario hash, the seed and n_base relevant to ``kind``
    ('sobol', 'montecarlo' or None), and the full scenario."""
    seed = {"sobol": scenario.seed_sobol, "montecarlo": scenario.seed_montecarlo}.get(kind)
    n_base = scenario.sobol.n_base if kind == "sobol" else (scenario.n_montecarlo if kind == "montecarlo" else None)
    return {"rvmodel.scenario_hash": scenario.hash(), "rvmodel.scenario": scenario.name,
            "rvmodel.seed": seed, "rvmodel.n_base": n_base, "rvmodel.config": scenario.to_dict()}


def write_analysis_table(df, path, schema: pa.Schema, scenario, kind: str | None = None):
    """Write an analysis table with its schema and :func:`table_metadata`."""
    return write_table(df, path, schema, table_metadata(scenario, kind))


# The decision analyses' schemas (rvmodel.study.decide) and UNITLESS, which names their
# columns, are built on first use: decide imports scipy.stats and the rare-event and
# allocation methods, most of a second that every other workflow job would pay at start.
_LAZY = ("SURROGATE_SCHEMA", "SURROGATE_SOBOL_SCHEMA", "RARE_EVENT_SCHEMA", "ALLOCATION_SCHEMA",
         "ALLOCATION_PATH_SCHEMA", "UNITLESS")


def _decision_schemas() -> dict:
    from rvmodel.study.decide import (ALLOCATION_COLUMNS, ALLOCATION_PATH_COLUMNS, RARE_EVENT_COLUMNS,
                                      SURROGATE_COLUMNS, SURROGATE_SOBOL_COLUMNS)

    SURROGATE_SCHEMA = _schema(SURROGATE_COLUMNS, {"metric": _S, "degree": _I, "n_terms": _I, "n_train": _I,
                                                   "n_test": _I}
                               | {c: _F for c in ("q_norm", "loo_q2", "q2", "rmse", "max_abs_error")})
    SURROGATE_SOBOL_SCHEMA = _schema(SURROGATE_SOBOL_COLUMNS, {"error_type": _S, "label": _S, "metric": _S,
                                                             "screened": _B, "disagree": _B}
                                     | {c: _F for c in SURROGATE_SOBOL_COLUMNS[3:-2]})
    RARE_EVENT_SCHEMA = _schema(RARE_EVENT_COLUMNS, {"metric": _S, "consistent": _B}
                                | {c: _I for c in ("n_runs", "n_failed_runs", "n_out_of_spec", "crude_n_runs")}
                                | {c: _F for c in RARE_EVENT_COLUMNS if c not in ("metric", "consistent", "n_runs",
                                                                              "n_failed_runs", "n_out_of_spec",
                                                                              "crude_n_runs")})
    ALLOCATION_SCHEMA = _schema(ALLOCATION_COLUMNS, {"error_type": _S, "label": _S}
                                | {c: _F for c in ALLOCATION_COLUMNS[2:]})
    ALLOCATION_PATH_SCHEMA = _schema(ALLOCATION_PATH_COLUMNS, {"iteration": _I, "relative_cost": _F,
                                                               "predicted_yield_pct": _F})
    #: Float columns that are dimensionless by design, per table (for rvmodel.io.tables.check_unit_suffixes).
    UNITLESS = {"design": [], "results": [], "local": [], "sobol": ["s1", "s1_conf", "st", "st_conf"],
                "convergence": ["s1", "s1_conf", "st", "st_conf"], "linear_vs_sobol": ["st"], "monte_carlo": ["cpk"],
                "readings": [], "closest_readings": ["relative_difference"],
                # limits in the unit the metric column's name ends in
                "limit_yield": ["lower_limit", "upper_limit", "cpk", "cpk_low", "cpk_high"],
                "acceptance_summary": ACCEPTANCE_SUMMARY_COLUMNS[3:],
                # errors in the unit the metric column's name ends in
                "surrogate": ["q_norm", "loo_q2", "q2", "rmse", "max_abs_error"],
                "surrogate_sobol": SURROGATE_SOBOL_COLUMNS[3:-2],
                "rare_event": ["lower_limit", "upper_limit", "beta_form", "probability", "cov", "probability_low",
                               "probability_high", "cpk_equivalent", "cpk_equivalent_low", "cpk_equivalent_high"],
                "allocation": ["scale", "cost_weight"], "allocation_path": ["relative_cost"]}
    return {"SURROGATE_SCHEMA": SURROGATE_SCHEMA, "SURROGATE_SOBOL_SCHEMA": SURROGATE_SOBOL_SCHEMA,
            "RARE_EVENT_SCHEMA": RARE_EVENT_SCHEMA, "ALLOCATION_SCHEMA": ALLOCATION_SCHEMA,
            "ALLOCATION_PATH_SCHEMA": ALLOCATION_PATH_SCHEMA, "UNITLESS": UNITLESS}


def __getattr__(name: str):
    if name in _LAZY:
        globals().update(_decision_schemas())
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
