# Figures of a scenario, one job per figure (small jobs: grouped together on a
# cluster); {plot} names the figure, PLOT_INPUTS (common.smk) the tables it draws.


rule plot:
    """One figure of a scenario, drawn by rvmodel.io.plots."""
    input:
        unpack(plot_inputs),
    output:
        report(
            f"{RESULTS}/{{scenario}}/plots/{{plot}}.png",
            caption="../report/plot.rst",
            category="{scenario}",
            subcategory="Figures",
            labels={"figure": "{plot}"},
        ),
    log:
        f"{LOGS}/{{scenario}}/plots/{{plot}}.log",
    message:
        "Plotting {wildcards.plot} of scenario {wildcards.scenario}"
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/plot.py"
