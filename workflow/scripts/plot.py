"""Rules plot_*: one figure, drawn by rvmodel.analysis.plots."""

import sys

sys.path.insert(0, snakemake.scriptdir)  # noqa: F821
from _common import cap_threads, load_scenario, start  # noqa: E402

cap_threads()
log = start(snakemake)  # noqa: F821

import matplotlib  # noqa: E402

matplotlib.use("Agg")

from rvmodel.analysis import plots  # noqa: E402
from rvmodel.tables import read_table  # noqa: E402

rule = snakemake.rule  # noqa: F821
out = snakemake.output[0]  # noqa: F821
if rule == "plot_local_ranking":
    plots.plot_local_ranking(read_table(snakemake.input.local)[0], out)  # noqa: F821
elif rule == "plot_sensitivity_curves":
    plots.plot_sensitivity_curves(read_table(snakemake.input.local)[0], out)  # noqa: F821
elif rule == "plot_sobol_ranking":
    plots.plot_sobol_ranking(read_table(snakemake.input.indices)[0], out)  # noqa: F821
elif rule == "plot_te_distribution":
    scenario = load_scenario(snakemake.input.scenario, snakemake.wildcards.scenario)  # noqa: F821
    plots.plot_te_distribution(read_table(snakemake.input.results)[0], scenario, out)  # noqa: F821
else:
    raise ValueError(f"plot.py does not draw for rule {rule!r}")
log.info("wrote %s", out)
