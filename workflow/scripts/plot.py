"""Rule plot: one figure of a scenario ({plot}), drawn by rvmodel.io.plots."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

import matplotlib  # noqa: E402

matplotlib.use("Agg")

from rvmodel.io import plots  # noqa: E402
from rvmodel.io.tables import read_table  # noqa: E402

figure = snakemake.wildcards.plot  # noqa: F821
inputs = snakemake.input  # noqa: F821
out = snakemake.output[0]  # noqa: F821
if figure == "local_ranking":
    plots.plot_local_ranking(read_table(inputs.local)[0], out)
elif figure == "sensitivity_curves":
    plots.plot_sensitivity_curves(read_table(inputs.local)[0], out)
elif figure == "sobol_ranking":
    plots.plot_sobol_ranking(read_table(inputs.indices)[0], out)
elif figure == "te_distribution":
    scenario = load_scenario(inputs.scenario, snakemake.wildcards.scenario)  # noqa: F821
    plots.plot_te_distribution(read_table(inputs.results)[0], scenario, out)
elif figure == "surrogate_sobol":
    plots.plot_surrogate_sobol(read_table(inputs.sobol)[0], out)
elif figure == "allocation_path":
    scenario = load_scenario(inputs.scenario, snakemake.wildcards.scenario)  # noqa: F821
    plots.plot_allocation_path(read_table(inputs.path)[0], 1.0 - scenario.allocation["target_failure_probability"], out)
elif figure == "acceptance_distribution":
    scenario = load_scenario(inputs.scenario, snakemake.wildcards.scenario)  # noqa: F821
    plots.plot_acceptance_distribution(read_table(inputs.results)[0], scenario, out)
else:
    raise ValueError(f"plot.py draws no figure {figure!r}")
log.info("wrote %s", out)
