"""Rule source_readings: the scenario's local study under every combination of the
source's open readings, and the reading closest to each stated sensitivity."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
from rvmodel.study.readings import closest_readings, reproduction_markdown, reproduction_table  # noqa: E402
from rvmodel.io.tables import atomic_write, write_table  # noqa: E402

scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
magnitude = scenario.compare_readings_um
table = reproduction_table(scenario, magnitude_um=magnitude, n_jobs=snakemake.threads)  # noqa: F821
closest = closest_readings(table)
meta = metadata(scenario, magnitude_um=magnitude)
write_table(table, snakemake.output.table, schemas.READINGS_SCHEMA, meta)  # noqa: F821
write_table(closest, snakemake.output.closest, schemas.CLOSEST_READINGS_SCHEMA, meta)  # noqa: F821
page = reproduction_markdown(table, closest)
atomic_write(snakemake.output.page, lambda handle: handle.write(page), mode="w")  # noqa: F821
log.info("source readings: %d rows, %d stated values compared", len(table), len(closest))
