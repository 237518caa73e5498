# A short Markdown summary per scenario: the rankings side by side, and the runs
# that failed (each listed, with what every analysis did with it).


rule report:
    input:
        unpack(decide_inputs),
        scenario=rules.resolve_scenario.output[0],
        # the designs and their runs, for the section "Failed runs"
        design_sobol=f"{RESULTS}/{{scenario}}/design_sobol.parquet",
        results_sobol=f"{RESULTS}/{{scenario}}/results_sobol.parquet",
        design_montecarlo=f"{RESULTS}/{{scenario}}/design_montecarlo.parquet",
        results_montecarlo=f"{RESULTS}/{{scenario}}/results_montecarlo.parquet",
        local=rules.local.output[0],
        indices=rules.sobol.output.indices,
        linear_vs_sobol=rules.linear_vs_sobol.output[0],
        montecarlo=rules.montecarlo.output[0],
        yields=rules.montecarlo.output.yields,
        plots=[f"{RESULTS}/{{scenario}}/plots/{plot}.png" for plot in PLOTS],
    output:
        report(
            f"{RESULTS}/{{scenario}}/report.md",
            caption="../report/table.rst",
            category="{scenario}",
            subcategory="Summary",
        ),
    message:
        "Writing the report of scenario {wildcards.scenario}"
    log:
        f"{LOGS}/{{scenario}}/report.log",
    conda:
        "../envs/rvmodel.yaml"
    script:
        "../scripts/report.py"
