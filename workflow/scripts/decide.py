"""Rules surrogate, rare_event and allocation: rvmodel.study.decide on one scenario."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, metadata, schema, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

from rvmodel.study import decide  # noqa: E402

from rvmodel.io import schemas
from rvmodel.io.tables import read_table, write_table  # noqa: E402

rule = snakemake.rule  # noqa: F821
scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
out = snakemake.output  # noqa: F821


def surrogates():
    """The chaoses of the Saltelli runs (validated on the Monte Carlo runs) and their table."""
    inputs = snakemake.input  # noqa: F821
    train = decide.surrogate_training_runs(scenario, read_table(inputs.design_sobol)[0],
                                           read_table(inputs.results_sobol)[0])
    test = read_table(inputs.design_montecarlo)[0], read_table(inputs.results_montecarlo)[0]
    chaoses, table = decide.fit_surrogates(scenario, *train, *test)
    return chaoses, table, train, test


if rule == "surrogate":
    chaoses, table, train, _ = surrogates()
    meta = metadata(scenario, "sobol", validation=table.to_dict(orient="records"))
    write_table(table, out.table, schema(schemas.SURROGATE_SCHEMA, scenario), meta)
    sobol = decide.surrogate_tables(scenario, chaoses, *train, read_table(snakemake.input.indices)[0])  # noqa: F821
    write_table(sobol, out.sobol, schema(schemas.SURROGATE_SOBOL_SCHEMA, scenario), meta)
    log.info("surrogate: Q2 %s; %d disagreements with SALib", table["q2"].round(4).tolist(), int(sobol["disagree"].sum()))
elif rule == "rare_event":
    chaoses, table, _, test = surrogates()
    result = decide.rare_event_yield(scenario, chaoses, test[1], n_jobs=snakemake.threads,  # noqa: F821
                                     surrogate_table=table)
    write_table(result, out[0], schema(schemas.RARE_EVENT_SCHEMA, scenario),
                metadata(scenario, "montecarlo", surrogate_validation=table.to_dict(orient="records")))
    log.info("rare event: ppm %s, CoV %s", result["out_of_spec_ppm"].round(3).tolist(), result["cov"].round(3).tolist())
elif rule == "allocation":
    from rvmodel.study.runner import evaluate_design

    design = decide.allocation_design(scenario)
    results = evaluate_design(scenario, design, n_jobs=snakemake.threads)  # noqa: F821
    table, path, surrogate_table, summary = decide.allocate_tolerances(scenario, design, results,
                                                                       n_jobs=snakemake.threads)  # noqa: F821
    meta = metadata(scenario, None, allocation=summary, surrogate_validation=surrogate_table.to_dict(orient="records"))
    write_table(table, out.table, schema(schemas.ALLOCATION_SCHEMA, scenario), meta)
    write_table(path, out.path, schema(schemas.ALLOCATION_PATH_SCHEMA, scenario), meta)
    write_table(surrogate_table, out.surrogate, schema(schemas.SURROGATE_SCHEMA, scenario), meta)
    log.info("allocation: %s", summary)
else:
    raise ValueError(f"decide.py does not run rule {rule!r}")
