"""Rule montecarlo: yield, ppm and Cpk of the Monte Carlo runs, with the linear stacks."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
from rvmodel.study.montecarlo import limit_yields, monte_carlo_summary  # noqa: E402
from rvmodel.io.tables import read_table, write_table  # noqa: E402

scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
results, _ = read_table(snakemake.input.results)  # noqa: F821
local_table, _ = read_table(snakemake.input.local)  # noqa: F821
summary = monte_carlo_summary(scenario, results, local_table=local_table)
write_table(summary, snakemake.output[0], schema(schemas.MONTE_CARLO_SCHEMA, scenario),  # noqa: F821
            metadata(scenario, "montecarlo"))
yields = limit_yields(scenario, results, conf_level=scenario.sobol.conf_level)
write_table(yields, snakemake.output.yields, schema(schemas.LIMIT_YIELD_SCHEMA, scenario),  # noqa: F821
            metadata(scenario, "montecarlo"))
log.info("monte carlo summary: %d rows; joint yield %.2f %%", len(summary), yields["yield_pct"].iloc[-1])
