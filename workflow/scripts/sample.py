"""Rule sample: the design (one error set per row) of one kind, as Parquet."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, seed_of, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
from rvmodel.study.design import sample_design  # noqa: E402
from rvmodel.io.tables import write_table  # noqa: E402

kind = snakemake.wildcards.kind  # noqa: F821
scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
design = sample_design(scenario, kind)
seed = seed_of(scenario, kind)
write_table(design, snakemake.output[0], schema(schemas.DESIGN_SCHEMA, scenario),  # noqa: F821
            metadata(scenario, kind, n_rows=len(design)))
log.info("%s design: %d rows, seed %s", kind, len(design), seed)
