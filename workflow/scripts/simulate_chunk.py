"""Rule simulate_chunk: run the model on one chunk of design rows."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.io import schemas  # noqa: E402
from rvmodel.study.runner import evaluate_design  # noqa: E402
from rvmodel.io.tables import read_table, write_table  # noqa: E402

kind = snakemake.wildcards.kind  # noqa: F821
chunk = int(snakemake.wildcards.chunk)  # noqa: F821
size = int(snakemake.params.chunk_size)  # noqa: F821
scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
design, _ = read_table(snakemake.input.design)  # noqa: F821
part = design.iloc[chunk * size:(chunk + 1) * size].reset_index(drop=True)
if part.empty:
    raise ValueError(f"chunk {chunk} of size {size} is past the end of the {kind} design ({len(design)} rows)")
log.info("%s chunk %d: rows %d..%d of %d, n_jobs %d", kind, chunk, chunk * size,
         chunk * size + len(part) - 1, len(design), snakemake.threads)  # noqa: F821
results = evaluate_design(scenario, part, n_jobs=snakemake.threads, progress=False)  # noqa: F821
write_table(results, snakemake.output[0], schema(schemas.RESULTS_SCHEMA, scenario),  # noqa: F821
            metadata(scenario, kind, chunk=chunk, chunk_size=size))
log.info("wrote %d results", len(results))
