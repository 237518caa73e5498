"""Rule report: the Markdown summary of one scenario, assembled by rvmodel.study.report."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

import os  # noqa: E402

from rvmodel.study.decide import report_sections  # noqa: E402
from rvmodel.study.globalsa import saltelli_refusal  # noqa: E402
from rvmodel.study.report import failed_runs_table, scenario_report, write_report  # noqa: E402
from rvmodel.io.tables import read_table  # noqa: E402

scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
out = snakemake.output[0]  # noqa: F821
inputs = snakemake.input  # noqa: F821


def table(name):
    return read_table(inputs[name])[0] if name in inputs.keys() else None


allocation_summary = read_table(inputs["allocation"])[1]["rvmodel.allocation"] if "allocation" in inputs.keys() else None
sections = report_sections(scenario, table("surrogate"), table("surrogate_sobol"), table("rare_event"),
                           table("allocation"), allocation_summary)
runs = {kind: (read_table(inputs[f"design_{kind}"])[0], read_table(inputs[f"results_{kind}"])[0])
        for kind in ("sobol", "montecarlo")}
local_table = read_table(snakemake.input.local)[0]  # noqa: F821
failed = failed_runs_table(scenario, runs, local_table)
decide_plots = [inputs[k] for k in ("plot_acceptance_distribution", "plot_surrogate_sobol", "plot_allocation_path")
                if k in inputs.keys()]
text = scenario_report(
    scenario,
    local_table,
    read_table(snakemake.input.indices)[0],  # noqa: F821
    read_table(snakemake.input.linear_vs_sobol)[0],  # noqa: F821
    read_table(snakemake.input.montecarlo)[0],  # noqa: F821
    plots=[os.path.relpath(p, os.path.dirname(out)) for p in [*snakemake.input.plots, *decide_plots]],  # noqa: F821
    limit_yields=read_table(snakemake.input.yields)[0],  # noqa: F821
    sections=sections,
    failed_runs=failed,
    sobol_refusal=saltelli_refusal(*runs["sobol"]),
    acceptance_summary=table("acceptance_summary"),
)
write_report(out, text)
log.info("report written to %s (%d failed runs listed)", out, len(failed))
