"""Rule montecarlo_acceptance: the Monte Carlo spread of lost motion and torsional rigidity."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
from rvmodel.study.montecarlo import acceptance_summary  # noqa: E402
from rvmodel.io.tables import read_table, write_table  # noqa: E402

scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
results, _ = read_table(snakemake.input.results)  # noqa: F821
summary = acceptance_summary(scenario, results)
write_table(summary, snakemake.output[0], schemas.ACCEPTANCE_SUMMARY_SCHEMA,  # noqa: F821
            metadata(scenario, "montecarlo"))
log.info("acceptance summary: %d rows", len(summary))
