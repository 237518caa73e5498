"""Rule sobol: Sobol' indices and their convergence from the gathered runs."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
import warnings  # noqa: E402

from rvmodel.study.globalsa import saltelli_refusal, sobol_indices  # noqa: E402
from rvmodel.io.tables import read_table, write_table  # noqa: E402

scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
design, _ = read_table(snakemake.input.design)  # noqa: F821
results, _ = read_table(snakemake.input.results)  # noqa: F821
refusal = saltelli_refusal(design, results)
with warnings.catch_warnings():
    warnings.simplefilter("ignore", RuntimeWarning)  # the refusal is logged and kept below
    indices, convergence = sobol_indices(scenario, design, results)
if refusal is not None:
    log.warning("%s", refusal)
# a refused analysis (failed runs) has NaN indices, and says why in its metadata
meta = metadata(scenario, "sobol", refused=refusal)
write_table(indices, snakemake.output.indices, schema(schemas.SOBOL_SCHEMA, scenario), meta)  # noqa: F821
write_table(convergence, snakemake.output.convergence,  # noqa: F821
            schema(schemas.CONVERGENCE_SCHEMA, scenario), meta)
log.info("sobol: %d index rows, %d convergence rows", len(indices), len(convergence))
