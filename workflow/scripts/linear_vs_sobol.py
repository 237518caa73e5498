"""Rule linear_vs_sobol: linearised (local) variance shares next to the Sobol' indices."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
from rvmodel.study.globalsa import linear_vs_sobol  # noqa: E402
from rvmodel.io.tables import read_table, write_table  # noqa: E402

scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
local_table, _ = read_table(snakemake.input.local)  # noqa: F821
indices, _ = read_table(snakemake.input.indices)  # noqa: F821
table = linear_vs_sobol(scenario, local_table, indices)
write_table(table, snakemake.output[0], schema(schemas.LINEAR_VS_SOBOL_SCHEMA, scenario),  # noqa: F821
            metadata(scenario))
log.info("linear vs sobol: %d rows", len(table))
