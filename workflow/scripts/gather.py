"""Rule gather: concatenate the chunks of a design, in design order."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

import pandas as pd  # noqa: E402

from rvmodel.io import schemas  # noqa: E402
from rvmodel.io.tables import read_table, write_table  # noqa: E402

kind = snakemake.wildcards.kind  # noqa: F821
scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
design, _ = read_table(snakemake.input.design)  # noqa: F821
frames = []
for path in snakemake.input.chunks:  # noqa: F821
    frame, meta = read_table(path)
    if meta.get("rvmodel.scenario_hash") != scenario.hash():
        raise ValueError(f"{path}: computed for scenario hash {meta.get('rvmodel.scenario_hash')}, "
                         f"not {scenario.hash()}; delete the stale chunks")
    frames.append(frame)
results = pd.concat(frames, ignore_index=True)
if list(results["sample_id"]) != list(design["sample_id"]):
    raise ValueError(f"the chunks hold {len(results)} rows whose sample_ids do not match the "
                     f"{len(design)} rows of the {kind} design")
# No chunking in the metadata: the table is the same whatever the chunk size.
write_table(results, snakemake.output[0], schema(schemas.RESULTS_SCHEMA, scenario),  # noqa: F821
            metadata(scenario, kind, n_rows=len(results)))
log.info("gathered %d chunks, %d rows", len(frames), len(results))
# a failed run is marked, never a silent NaN: -1 in its run record and its failure_message;
# the analyses handle it and the report lists it (section "Failed runs")
from rvmodel.study.runner import failed_runs  # noqa: E402

failed = results.loc[failed_runs(results), "sample_id"].tolist()
if failed:
    log.warning("%d failed runs, sample_ids %s (failure_message says why)", len(failed), failed[:20])
