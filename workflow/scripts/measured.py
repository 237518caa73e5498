"""Rules measured_units and measured_assemble: a measured data set's units, and the
selective assembly of its lots (docs/measured.md)."""

import sys
from pathlib import Path

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io.measured import read_measurements, units_schema, units_table  # noqa: E402
from rvmodel.simulation import SimulationConfig  # noqa: E402
from rvmodel.io.tables import scenario_hash, write_table  # noqa: E402

POOL_MIN_UNITS = 500  # measured: 100 units ran in 14 s in one process, 33 s with 2 loky workers

settings = dict(snakemake.params.measured)  # noqa: F821
measurements = read_measurements(Path(snakemake.input[0]).parent)  # noqa: F821
config = SimulationConfig.from_dict(settings.get("simulation"))
meta = {"rvmodel.config": settings, "rvmodel.scenario_hash": scenario_hash(settings),
        "rvmodel.seed": settings.get("seed", 0)}
if snakemake.rule == "measured_units":  # noqa: F821
    # A worker pool costs seconds to start (each worker loads rvmodel and its kernels):
    # more than a few hundred single runs cost in one process, so small data sets run in one.
    n_jobs = snakemake.threads if len(measurements.units) >= POOL_MIN_UNITS else 1  # noqa: F821
    table = units_table(measurements, config, n_jobs=n_jobs)
    write_table(table, snakemake.output[0], units_schema(), meta)  # noqa: F821
    log.info("%d measured units", len(table))
else:
    from rvmodel.study.selective import selective_assembly, write_selective

    limit = float(settings["spec_limit_arcsec"])
    result = selective_assembly(measurements, config, limit, metric=settings.get("spec_metric", "te_p2p"),
                                objective=settings.get("objective", "yield"),
                                n_random=settings.get("n_random", 200), seed=settings.get("seed", 0))
    write_selective(result, Path(snakemake.output.units).parent, meta, limit)  # noqa: F821
    log.info("selective assembly (%s): %d model runs, additive model within %.3f arcsec of the model",
             result.method, result.model_runs, result.surrogate_error_arcsec)
