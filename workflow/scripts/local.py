"""Rule local: one-at-a-time local sensitivity sweep, joblib n_jobs = threads."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
from rvmodel.study.local import local_sensitivity  # noqa: E402
from rvmodel.io.tables import write_table  # noqa: E402

scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
table = local_sensitivity(scenario, n_jobs=snakemake.threads, progress=False)  # noqa: F821
write_table(table, snakemake.output[0], schema(schemas.LOCAL_SCHEMA, scenario), metadata(scenario))  # noqa: F821
log.info("local sensitivity: %d rows", len(table))
